"""API keys come from the environment only, and are scrubbed from anything we write, raise or log.

The policy (README, "Keys"):

* a key must be at least `MIN_KEY_LEN` characters of printable ASCII without spaces: anything else (a pasted
  line break, a short placeholder such as `x`) is refused with a classified `auth` error that names the
  variable, never the value. A short key could not be told apart from ordinary words in the text we scrub,
  and a key with control characters is printed escaped by the libraries that reject it;
* `redact` replaces every configured key in every form it can be printed in: raw, backslash-escaped (repr,
  JSON), percent-encoded, and in any letter case. The engine applies it to exception messages, replies,
  transcripts and cache rows; `install_log_filter` applies it to every log record of every logger at
  creation, before any handler or filter sees it (message, arguments, traceback and stack text).
"""

from __future__ import annotations

import functools
import json
import logging
import os
import re
import traceback
from typing import Any
from urllib.parse import quote, quote_plus

from llmtamp.errors import ProviderError

KEY_VARIABLES = {
    "gemini": ("GEMINI_API_KEY", "GOOGLE_API_KEY"),
    "openai": ("OPENAI_API_KEY",),
}
_ALL_VARIABLES = tuple(v for names in KEY_VARIABLES.values() for v in names)
PLACEHOLDER = "[redacted]"
MIN_KEY_LEN = 8  # real keys are 39 (Gemini) or 50+ (OpenAI) characters; shorter ones are refused, not sent


def api_key(provider: str, *, required: bool = True) -> str | None:
    """The key for a provider from its environment variables; a classified auth error if missing or unusable."""
    for name in KEY_VARIABLES[provider]:
        value = os.environ.get(name, "").strip()
        if value:
            _check_key(name, value)
            return value
    if required:
        names = " or ".join(KEY_VARIABLES[provider])
        raise ProviderError("auth", f"no API key: set {names} in the environment")
    return None


def _check_key(name: str, value: str) -> None:
    """Refuse a value no provider issues as a key; the message names the variable and never shows the value."""
    if not all("!" <= c <= "~" for c in value):
        raise ProviderError("auth", f"{name} is not a usable key: it holds a space, a control character (e.g. a "
                                    "pasted line break) or a non-ASCII character; keys are printable ASCII")
    if len(value) < MIN_KEY_LEN:
        raise ProviderError("auth", f"{name} is not a usable key: it is {len(value)} characters long, and keys under "
                                    f"{MIN_KEY_LEN} are refused (they cannot be kept out of output); for a server "
                                    f"that needs no key, unset {name}")


def _secrets() -> tuple[str, ...]:
    """The keys that can be sent: values a refused key could not be are left out (they never leave here)."""
    values = {os.environ.get(n, "").strip() for n in _ALL_VARIABLES}
    return tuple(sorted(v for v in values if len(v) >= MIN_KEY_LEN))


def _forms(secret: str) -> set[str]:
    """The ways a library or server may print a key: raw, escaped as repr/JSON/bytes repr do, percent-encoded."""
    return {
        secret,
        repr(secret)[1:-1],
        json.dumps(secret)[1:-1],
        json.dumps(secret, ensure_ascii=False)[1:-1],
        secret.encode("unicode_escape").decode("ascii"),
        repr(secret.encode("utf-8", "backslashreplace"))[2:-1],
        quote(secret, safe=""),
        quote_plus(secret, safe=""),
    }


@functools.lru_cache(maxsize=8)
def _pattern(secrets: tuple[str, ...]) -> re.Pattern[str]:
    forms = sorted({f for s in secrets for f in _forms(s)}, key=len, reverse=True)  # longest first
    return re.compile("|".join(re.escape(f) for f in forms), re.IGNORECASE)


def redact(text: str) -> str:
    """`text` with every configured API key, in any printed form and letter case, replaced by a placeholder."""
    secrets = _secrets()
    return _pattern(secrets).sub(PLACEHOLDER, text) if secrets else text


def _scrub(record: logging.LogRecord) -> None:
    """Redact a log record in place: its formatted message, traceback and stack (handlers see only these)."""
    try:
        message = record.getMessage()
    except Exception:  # noqa: BLE001 - a bad format string is logging's to report; keep the raw parts
        message = f"{record.msg} {record.args}"
    record.msg, record.args = redact(message), None
    if record.exc_info:
        record.exc_text = redact("".join(traceback.format_exception(*record.exc_info)).rstrip("\n"))
        record.exc_info = None  # a formatter would otherwise print the unredacted exception again
    elif record.exc_text:
        record.exc_text = redact(record.exc_text)
    if record.stack_info:
        record.stack_info = redact(record.stack_info)


def install_log_filter() -> None:
    """Scrub keys from every log record, of every logger and at every level, as it is made (idempotent).

    A record factory, not logger filters: a filter on a logger does not see records that propagate from its
    child loggers, and HTTP libraries create child loggers (which log headers) after we could attach any.
    """
    factory = logging.getLogRecordFactory()
    if getattr(factory, "redacts_keys", False):
        return

    def make(*args: Any, **kwargs: Any) -> logging.LogRecord:
        record = factory(*args, **kwargs)
        if _secrets():
            _scrub(record)
        return record

    make.redacts_keys = True  # type: ignore[attr-defined]
    logging.setLogRecordFactory(make)
