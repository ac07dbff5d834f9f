"""`build(planner_id, domain, spec, artifacts) -> LlmSetup`: the components a planner name asks for, wired.

One model per run, opened from `spec.model` with the spec's record/replay cache and token protocol; every
component shares its ledger (tokens per role) and the run's FailureCounters. DIRECT or THINKING comes from
the planner name. Components: pddl (LlmTaskPlanner), poses (the sampler module's LLM samplers as stream
overrides), pddl+poses (both, separate chats), integrated (IntegratedPlanner plus its proposal-fed stream
overrides), model (the MODEL designer's own PDDLStream problem).

Tests and embedders may pass a ready ChatModel as `spec.options["llm_model"]` instead of a model string.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from llmtamp.domains.base import DomainInstance
from llmtamp.errors import ProviderError, ConfigError, LlmTampError, TokenLimitError
from llmtamp.identity import PlannerId
from llmtamp.llm_planners.setup import FailureCounters, LlmSetup
from llmtamp.records import RunRecord, RunSpec

log = logging.getLogger(__name__)

MAX_ROUNDS = 4  # answers per planning call (the first plus three repairs)
# An in-process model's call cannot be interrupted at the time limit, so its answers are bounded by default;
# hosted models answer fast and get no bound (as in the reference). Override: options["llm_max_output_tokens"].
LOCAL_MAX_OUTPUT_TOKENS = 512


def open_run_model(spec: RunSpec):
    """(model, owned): the injected ChatModel, or one opened from spec.model with the spec's cache/protocol."""
    injected = spec.options.get("llm_model")
    if injected is not None:
        if not hasattr(injected, "start_chat"):
            raise ConfigError("options['llm_model'] must be a ChatModel")
        return injected, False
    if not spec.model or spec.model == "none":
        raise ConfigError("an LLM planner needs --model provider:model (e.g. local:smollm2-135m)")
    from llmtamp.llm import ResponseCache, TokenLedger, open_model
    from llmtamp.sim.errormodel import is_sim

    cache = ResponseCache(spec.cache_path, spec.cache_mode) if spec.cache_path and spec.cache_mode != "off" else None
    limit = spec.options.get("rate_limit")  # set by the harness for runs that share a provider quota
    limiter = None
    if limit:
        from llmtamp.llm.ratelimit import SharedTokenBucket

        limiter = SharedTokenBucket(limit["state_path"], limit["quota"], limit["tokens_per_minute"])
    engine = dict(cache=cache, protocol=spec.token_protocol, ledger=TokenLedger(), rate_limiter=limiter)
    if is_sim(spec.model):  # the simulated LLM: a separate server process behind the openai: backend
        from llmtamp.sim.launch import URL_OPTION, open_sim_model

        return open_sim_model(spec.model, spec.options.get(URL_OPTION), **engine), True
    model = open_model(spec.model, **engine)
    return model, True


def _samplers(domain: DomainInstance, model, counters: FailureCounters, pid: PlannerId, spec: RunSpec,
              deadline: float, errors: list, max_tokens: int | None) -> dict:
    try:
        from llmtamp.llm_planners.sampler import build_samplers
    except ImportError as exc:
        raise ConfigError(f"the POSES component is not available: {exc}") from None
    if not domain.llm_samplers:
        raise ConfigError(f"domain {domain.name} has no streams the POSES component can replace")
    return build_samplers(domain, model, counters, pid.mode, spec.seed, deadline=deadline, errors=errors,
                          max_output_tokens=max_tokens)


def build(pid: PlannerId, domain: DomainInstance, spec: RunSpec, artifacts: Path | None) -> LlmSetup:
    """The LlmSetup for `pid` on `domain` (contract in setup.py)."""
    if not pid.uses_llm:
        raise ConfigError(f"planner {pid.name} uses no LLM")
    deadline = spec.options.get("deadline_monotonic", time.monotonic() + spec.time_limit_s)
    model, owned = open_run_model(spec)
    if hasattr(model, "deadline"):
        model.deadline = deadline  # in-process models stop generating when the run's time is up
    counters = FailureCounters()
    errors: list[LlmTampError] = []  # provider failures inside streams (the engine treats them as failed samples)
    setup = LlmSetup(artifacts=artifacts)
    planners: list[Any] = []
    max_rounds = int(spec.options.get("llm_max_rounds", MAX_ROUNDS))
    default_tokens = LOCAL_MAX_OUTPUT_TOKENS if getattr(model, "provider", "") == "local" else None
    max_tokens = spec.options.get("llm_max_output_tokens", default_tokens)
    if pid.llm in ("pddl", "pddl+poses"):
        from llmtamp.llm_planners.pddl_planner import LlmTaskPlanner

        planners.append(LlmTaskPlanner(model, counters, mode=pid.mode, seed=spec.seed, max_rounds=max_rounds,
                                       max_output_tokens=max_tokens))
    if pid.llm in ("poses", "pddl+poses"):
        setup.stream_overrides = _samplers(domain, model, counters, pid, spec, deadline, errors, max_tokens)
    if pid.llm == "integrated":
        from llmtamp.llm_planners.integrated import IntegratedPlanner

        planner = IntegratedPlanner(model, counters, domain, mode=pid.mode, seed=spec.seed, max_rounds=max_rounds,
                                    max_output_tokens=max_tokens)
        planners.append(planner)
        setup.stream_overrides = planner.stream_overrides()
    if pid.llm == "model":
        try:
            from llmtamp.llm_planners.model_design import design
        except ImportError as exc:
            raise ConfigError(f"the MODEL component is not available: {exc}") from None
        setup.problem, setup.stream_info = design(domain, model, counters, pid.mode, spec.seed, deadline)
    setup.task_planner = planners[0] if planners else None

    def fill(record: RunRecord) -> None:
        counters.fill(record)
        ledger = model.ledger
        record.counters.update(ledger.counters())
        record.llm_calls = ledger.llm_calls
        record.llm_time_s = ledger.llm_time_s
        record.quota_wait_s = ledger.quota_wait_s
        record.cost_usd = ledger.cost_usd()
        cut = [e for e in errors if isinstance(e, ProviderError) and e.kind == "timeout"]
        real_errors = [e for e in errors if e not in cut]
        if cut and not real_errors and record.outcome == "gave_up":
            record.outcome = "timeout"  # the sampler stopped asking because the run's time was up
        if real_errors and record.outcome in ("gave_up", "timeout"):
            # a sampler's provider failure ended its requests: the run did not fail on its own merits
            exc = real_errors[0]
            record.outcome = "token_limit" if isinstance(exc, TokenLimitError) else "error"
            record.error = f"{type(exc).__name__}: {exc}"[:2000]

    def close() -> None:
        for p in planners:
            p.close()
        if artifacts is not None and hasattr(model, "save_transcripts"):
            try:
                model.save_transcripts(artifacts / "transcripts")
            except OSError as exc:
                log.warning("could not save transcripts: %s", exc)
        if owned:
            model.close()

    setup.fill = fill
    setup.close = close
    return setup
