"""`open_model`: a model string `provider:model` to a ready ChatModel.

Providers: `gemini:<model>`, `openai:<model>`, `local:smollm2-135m` | `local:<path>.gguf` (bare
`local` means the bundled default), `scripted:<file.json>`. The simulated LLM `sim:<error model>` is parsed
here but opened by `llmtamp.model_specs` (a server of llmtamp.sim, which sits above this layer, behind the
`openai:` backend). Keyword options beyond the shared ones go to the backend (e.g. `timeout_s`,
`thinking_effort`, `n_ctx`).

`check_model(spec)` finds, without opening anything, what opening would refuse (a malformed spec, a bad
error model, a missing API key, a missing model or script file), so a command can refuse it before a run.
"""

from __future__ import annotations

import inspect
from typing import Any, Callable, Iterable

from llmtamp import timebase
from llmtamp.errors import ConfigError, did_you_mean
from llmtamp.llm.accounting import TokenLedger
from llmtamp.llm.base import EngineModel, RateLimiter
from llmtamp.llm.cache import ResponseCache
from llmtamp.llm.limits import ProviderLimits
from llmtamp.llm.retry import RetryPolicy

PROVIDERS = ("gemini", "openai", "local", "scripted", "sim")
EXAMPLE = "gemini:gemini-2.5-flash"
# a bare model name (no provider) that says its provider: "gpt-4o" -> "did you mean openai:gpt-4o?"
_GUESS = (("gpt", "openai"), ("o1", "openai"), ("o3", "openai"), ("o4", "openai"), ("gemini", "gemini"),
          ("smollm", "local"))


# What opening a provider's model imports: its SDK (seconds: `openai` alone is ~1-2 s) and our backend module. A
# sweep's forkserver imports these once (`preload_modules`), so its run processes inherit them instead of paying
# the import run by run; `sim:` models talk to their simulator through the openai backend.
_OPENAI = ("openai", "llmtamp.llm.openai_chat", "llmtamp.llm.bounded_http")
_PRELOAD = {
    "openai": _OPENAI,
    "sim": _OPENAI + ("llmtamp.sim.launch",),
    "gemini": ("google.genai", "llmtamp.llm.gemini_chat", "llmtamp.llm.bounded_http"),
    "local": ("llmtamp.llm.local",),  # not llama_cpp: a broken build raises more than ImportError, which would
                                      # stop the forkserver (it skips only ImportError); it imports in 0.2 s
    "scripted": ("llmtamp.llm.scripted",),
}


def preload_modules(specs: Iterable[str]) -> list[str]:
    """The modules the runs of these model specs import when they open their model (see `_PRELOAD`), in a fixed
    order; "none" and malformed specs add nothing (the runs report those themselves)."""
    out: list[str] = []
    for spec in sorted(set(specs)):
        try:
            provider, _ = parse_spec(spec)
        except ConfigError:
            continue
        out += [m for m in _PRELOAD[provider] if m not in out]
    return out


def parse_spec(spec: str) -> tuple[str, str]:
    """(provider, model) of a model string; ConfigError for anything malformed."""
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError(f"model must be a non-empty string like {EXAMPLE!r}")
    provider, sep, model = spec.strip().partition(":")
    if provider == "local" and not model:
        from llmtamp.llm.local import DEFAULT_LOCAL

        return provider, DEFAULT_LOCAL
    if not sep or provider not in PROVIDERS or not model:
        if sep:
            hint = did_you_mean(provider, PROVIDERS)
        else:
            guess = next((p for prefix, p in _GUESS if provider.lower().startswith(prefix)), None)
            hint = f" (did you mean {guess}:{spec.strip()}?)" if guess else ""
        raise ConfigError(f"model {spec!r} must be provider:model with provider one of {', '.join(PROVIDERS)}, "
                          f"e.g. {EXAMPLE}, openai:gpt-4o, local:smollm2-135m, sim:ideal{hint}")
    return provider, model


def _sim_here(spec: str) -> ConfigError:
    return ConfigError(f"model {spec.strip()!r} is the simulated LLM: open and check it with llmtamp.open_model / "
                       "llmtamp.check_model (llmtamp.model_specs), which start its server")


def check_model(spec: str, base_url: str | None = None) -> str:
    """`spec` stripped, or a ConfigError for what `open_model` would refuse: a malformed spec, a `sim:` spec
    (llmtamp.model_specs checks those), a missing API key (none is needed where a base URL points at another
    server), a missing local model or scripted-answers file. Opens nothing."""
    provider, model = parse_spec(spec)
    if provider == "sim":
        raise _sim_here(spec)
    if provider in ("openai", "gemini"):
        import os

        from llmtamp.llm.secrets import KEY_VARIABLES, api_key

        url = base_url or os.environ.get(f"{provider.upper()}_BASE_URL")
        if not url and api_key(provider, required=False) is None:
            raise ConfigError(f"model {spec.strip()!r} needs an API key: set {' or '.join(KEY_VARIABLES[provider])} "
                              f"in the environment (or {provider.upper()}_BASE_URL for another server)")
    elif provider == "local":
        from llmtamp.llm.local import resolve_model

        resolve_model(model)
    else:
        from llmtamp.llm.scripted import load_script

        load_script(model)
    return spec.strip()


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
    clock: Callable[[], float] = timebase.monotonic,  # the token window's clock: the run's time base
    **options: Any,
) -> EngineModel:
    """Open a model; see the module docstring. A missing key is ProviderError kind `auth`."""
    provider, model = parse_spec(spec)
    if provider == "sim":
        raise _sim_here(spec)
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
