"""`build(planner_id, domain, spec, artifacts, deadline) -> LlmSetup`: the components a planner name asks for, wired.

One model per run, opened from `spec.model` with the spec's record/replay cache, token protocol and retry
policy (`spec.settings.llm`); every
component shares its ledger (tokens per role) and the run's FailureCounters. DIRECT or THINKING comes from
the planner name. Components: pddl (LlmTaskPlanner), poses (the sampler module's LLM samplers as stream
overrides), pddl+poses (both, separate chats), integrated (IntegratedPlanner plus its proposal-fed stream
overrides), model (the MODEL designer's own PDDLStream problem).

Tests and embedders may pass a ready ChatModel as `spec.llm_model` instead of a model string.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from llmtamp.domains.base import DomainInstance
from llmtamp.errors import ConfigError
from llmtamp.identity import PlannerId
from llmtamp.llm.types import ChatModel
from llmtamp.llm_planners.setup import FailureCounters, LlmSetup
from llmtamp.records import RunRecord, RunSpec

log = logging.getLogger(__name__)

def open_run_model(spec: RunSpec):
    """(model, owned): the injected ChatModel, or one opened from spec.model with the spec's cache/protocol."""
    injected = spec.llm_model
    if injected is not None:
        if not isinstance(injected, ChatModel):
            raise ConfigError("RunSpec.llm_model must be a ChatModel")
        return injected, False
    if not spec.model or spec.model == "none":
        raise ConfigError("an LLM planner needs --model provider:model (e.g. local:smollm2-135m)")
    from llmtamp.llm import ResponseCache, TokenLedger, open_model
    from llmtamp.llm.retry import RetryPolicy
    from llmtamp.sim.errormodel import is_sim

    llm = spec.settings.llm
    if llm.cache_mode != "off" and not spec.cache_path:
        raise ConfigError(f"setting 'llm.cache_mode' = {llm.cache_mode.value!r} needs a cache file (--cache FILE)")
    cache = ResponseCache(spec.cache_path, llm.cache_mode) if spec.cache_path and llm.cache_mode != "off" else None
    limit = spec.rate_limit  # set by the harness for runs that share a provider quota
    limiter = None
    if limit:
        from llmtamp.llm.ratelimit import SharedTokenBucket

        limiter = SharedTokenBucket(limit.state_path, limit.quota, limit.tokens_per_minute)
    retry = RetryPolicy(rate_limit_retries=llm.rate_limit_retries, transient_retries=llm.transient_retries,
                        base_delay_s=llm.retry_base_delay_s, max_delay_s=llm.retry_max_delay_s)
    engine = dict(cache=cache, protocol=llm.token_protocol, ledger=TokenLedger(), rate_limiter=limiter, retry=retry)
    if is_sim(spec.model):  # the simulated LLM: a separate server process behind the openai: backend
        from llmtamp.sim.launch import open_sim_model

        return open_sim_model(spec.model, spec.sim_url, **engine), True
    model = open_model(spec.model, **engine)
    return model, True


def _samplers(domain: DomainInstance, model, counters: FailureCounters, pid: PlannerId, spec: RunSpec,
              deadline: float, max_tokens: int | None) -> dict:
    try:
        from llmtamp.llm_planners.sampler import build_samplers
    except ImportError as exc:
        raise ConfigError(f"the POSES component is not available: {exc}") from None
    if not domain.llm_samplers:
        raise ConfigError(f"domain {domain.name} has no streams the POSES component can replace")
    return build_samplers(domain, model, counters, pid.mode, spec.seed, deadline=deadline,
                          max_output_tokens=max_tokens)


def build(pid: PlannerId, domain: DomainInstance, spec: RunSpec, artifacts: Path | None, deadline: float,
          setup: LlmSetup | None = None) -> LlmSetup:
    """The LlmSetup for `pid` on `domain` (contract in setup.py); `deadline` is the run's end on time.monotonic().

    A caller passing its own `setup` gets `fill`/`close` on it as soon as the model is open, so a build that
    fails part-way (a MODEL design whose provider died) still reports the LLM use it had and saves transcripts.
    """
    if not pid.uses_llm:
        raise ConfigError(f"planner {pid.name} uses no LLM")
    setup = setup if setup is not None else LlmSetup(artifacts=artifacts)
    model, owned = open_run_model(spec)
    model.deadline = deadline  # no call starts, waits or evaluates past the run's end
    if artifacts is not None:  # evidence as it happens: a killed run keeps its transcripts and ledger
        model.transcript_dir = artifacts / "transcripts"
        model.ledger.log_path = artifacts / "llm_calls.jsonl"
    counters = FailureCounters()
    planners: list[Any] = []

    def fill(record: RunRecord) -> None:
        counters.fill(record)
        ledger = model.ledger
        record.counters.update(ledger.counters())
        record.llm_calls = ledger.llm_calls
        record.llm_time_s = ledger.llm_time_s
        record.quota_wait_s = ledger.quota_wait_s
        record.cost_usd = ledger.cost_usd()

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
    max_rounds = spec.settings.llm.max_rounds
    max_tokens = spec.settings.llm.output_tokens_for(getattr(model, "provider", ""))
    if pid.llm in ("pddl", "pddl+poses"):
        from llmtamp.llm_planners.pddl_planner import LlmTaskPlanner

        planners.append(LlmTaskPlanner(model, counters, mode=pid.mode, seed=spec.seed, max_rounds=max_rounds,
                                       max_output_tokens=max_tokens))
    if pid.llm in ("poses", "pddl+poses"):
        setup.stream_overrides = _samplers(domain, model, counters, pid, spec, deadline, max_tokens)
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
    return setup
