"""`open_model`: a model string `provider:model` to a ready ChatModel.

Providers: `gemini:<model>`, `openai:<model>`, `local:smollm2-135m` | `local:<path>.gguf` (bare
`local` means the bundled default) and `scripted:<file.json>`. Keyword options beyond the shared
ones go to the backend (e.g. `timeout_s`, `thinking_effort`, `n_ctx`).
"""

from __future__ import annotations

import inspect
import time
from typing import Any, Callable

from llmtamp.errors import ConfigError
from llmtamp.llm.accounting import TokenLedger
from llmtamp.llm.base import EngineModel, RateLimiter
from llmtamp.llm.cache import ResponseCache
from llmtamp.llm.limits import ProviderLimits
from llmtamp.llm.retry import RetryPolicy

PROVIDERS = ("gemini", "openai", "local", "scripted")


def parse_spec(spec: str) -> tuple[str, str]:
    """(provider, model) of a model string; ConfigError for anything malformed."""
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError("model must be a non-empty string like 'gemini:gemini-2.5-flash'")
    provider, sep, model = spec.strip().partition(":")
    if provider == "local" and not model:
        from llmtamp.llm.local import DEFAULT_LOCAL

        return provider, DEFAULT_LOCAL
    if not sep or provider not in PROVIDERS or not model:
        raise ConfigError(f"model {spec!r} must be provider:model with provider one of {PROVIDERS}")
    return provider, model


def open_model(
    spec: str,
    *,
    base_url: str | None = None,
    cache: ResponseCache | None = None,
    limits: ProviderLimits | None = None,
    protocol: str = "paper",
    rate_limiter: RateLimiter | None = None,
    ledger: TokenLedger | None = None,
    retry: RetryPolicy | None = None,
    clock: Callable[[], float] = time.monotonic,
    **options: Any,
) -> EngineModel:
    """Open a model; see the module docstring. A missing key is ProviderError kind `auth`."""
    provider, model = parse_spec(spec)
    backend = _backend(provider)
    accepted = set(inspect.signature(backend.__init__).parameters) - {"self", "model", "responder", "engine"}
    unknown = set(options) - accepted
    if unknown:
        raise ConfigError(f"unknown option(s) {sorted(unknown)} for {provider}: models (accepted: {sorted(accepted)})")
    engine: dict[str, Any] = dict(cache=cache, limits=limits, protocol=protocol, rate_limiter=rate_limiter, ledger=ledger, retry=retry, clock=clock)
    if base_url is not None and provider not in ("openai", "gemini"):
        raise ConfigError(f"base_url applies to openai: and gemini: models, not {provider}:")
    if provider in ("openai", "gemini"):
        return backend(model, base_url=base_url, **options, **engine)
    if provider == "local":
        return backend(model, **options, **engine)
    from llmtamp.llm.scripted import load_script

    return backend(load_script(model), name=model, **options, **engine)


def _backend(provider: str) -> Callable[..., EngineModel]:
    if provider == "openai":
        from llmtamp.llm.openai_chat import OpenAIModel

        return OpenAIModel
    if provider == "gemini":
        from llmtamp.llm.gemini_chat import GeminiModel

        return GeminiModel
    if provider == "local":
        from llmtamp.llm.local import LocalModel

        return LocalModel
    from llmtamp.llm.scripted import ScriptedModel

    return ScriptedModel
