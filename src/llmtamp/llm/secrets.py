"""API keys come from the environment only, and are scrubbed from anything we write or raise.

`redact` replaces the current value of every key variable with a placeholder; the engine applies it
to exception messages, transcripts and cache rows, and `SecretFilter` applies it to log records.
"""

from __future__ import annotations

import logging
import os

from llmtamp.errors import ProviderError

KEY_VARIABLES = {
    "gemini": ("GEMINI_API_KEY", "GOOGLE_API_KEY"),
    "openai": ("OPENAI_API_KEY",),
}
_ALL_VARIABLES = tuple(v for names in KEY_VARIABLES.values() for v in names)
PLACEHOLDER = "[redacted]"
_MIN_SECRET_LEN = 4  # shorter values would redact ordinary words


def api_key(provider: str, *, required: bool = True) -> str | None:
    """The key for a provider from its environment variables; a classified auth error if missing."""
    for name in KEY_VARIABLES[provider]:
        value = os.environ.get(name, "").strip()
        if value:
            return value
    if required:
        names = " or ".join(KEY_VARIABLES[provider])
        raise ProviderError("auth", f"no API key: set {names} in the environment")
    return None


def _secrets() -> list[str]:
    values = {os.environ.get(n, "").strip() for n in _ALL_VARIABLES}
    return sorted((v for v in values if len(v) >= _MIN_SECRET_LEN), key=len, reverse=True)


def redact(text: str) -> str:
    """`text` with every configured API key replaced by a placeholder."""
    for secret in _secrets():
        text = text.replace(secret, PLACEHOLDER)
    return text


class SecretFilter(logging.Filter):
    """Scrubs keys from log records (message and arguments) before any handler sees them."""

    def filter(self, record: logging.LogRecord) -> bool:
        if _secrets():
            record.msg = redact(record.getMessage())
            record.args = None
        return True


def install_log_filter(prefixes: tuple[str, ...] = ("llmtamp", "openai", "google_genai", "httpx", "httpcore")) -> None:
    """Attach a SecretFilter to every existing logger under these prefixes (idempotent).

    Logger filters do not see records that propagate from child loggers, so each child gets its own;
    call this after the SDK modules are imported, as the backends do.
    """
    names = [n for n in list(logging.Logger.manager.loggerDict) if n.split(".")[0].startswith(prefixes)]
    for name in set(names) | set(prefixes):
        logger = logging.getLogger(name)
        if not any(isinstance(f, SecretFilter) for f in logger.filters):
            logger.addFilter(SecretFilter())
