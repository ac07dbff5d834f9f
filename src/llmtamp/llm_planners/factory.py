"""The LLM wiring of a run: `open_context(spec, artifacts, deadline) -> LlmContext` opens the run's model, then
`wire(ctx, planner_id, domain, spec, deadline)` builds the components the planner name asks for into it.

One model per run, opened from `spec.model` with the spec's record/replay cache, token protocol and retry
policy (`spec.settings.llm`); every component shares its ledger (tokens per role) and the run's
FailureCounters. DIRECT or THINKING comes from the planner name. BUILDERS maps each component to the
function that wires it: pddl (LlmTaskPlanner), poses (the sampler module's LLM samplers as stream
overrides), pddl+poses (both, separate chats), integrated (IntegratedPlanner plus its proposal-fed stream
overrides), model (the MODEL designer's own PDDLStream problem).

Tests and embedders may pass a ready ChatModel as `spec.llm_model` instead of a model string.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from llmtamp.domains.base import DomainInstance
from llmtamp.errors import ConfigError
from llmtamp.identity import PlannerId
from llmtamp.llm.accounting import LEDGER_LOG
from llmtamp.settings.protocol import ProtocolSettings
from llmtamp.llm.types import ChatModel
from llmtamp.llm_planners import templates
from llmtamp.llm_planners.context import LlmContext
from llmtamp.records import RunSpec
from llmtamp.vocabulary import Component

if TYPE_CHECKING:
    from llmtamp.planners.pool import PlannerPool


def open_run_model(spec: RunSpec) -> tuple[ChatModel, bool]:
    """(model, owned): the injected ChatModel, or one opened from spec.model with the spec's cache/protocol."""
    injected = spec.llm_model
    if injected is not None:
        if not isinstance(injected, ChatModel):
            raise ConfigError("RunSpec.llm_model must be a ChatModel")
        return injected, False
    if not spec.model or spec.model == "none":
        raise ConfigError("an LLM planner needs --model provider:model (e.g. local:smollm2-135m)")
    from llmtamp.llm import ResponseCache, TokenLedger
    from llmtamp.llm.retry import RetryPolicy
    from llmtamp.model_specs import open_model
    from llmtamp.sim.errormodel import bind, is_sim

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
    engine: dict[str, Any] = dict(cache=cache, protocol=llm.token_protocol, ledger=TokenLedger(), rate_limiter=limiter, retry=retry)
    # the simulated LLM is a separate server process: the sweep's (spec.sim_url) or, without one, a private one;
    # a calibrated sim model is bound to the run's domain and planner first
    model = open_model(bind(spec.model, spec.domain.name, spec.planner.base, spec.planner.name),
                       base_url=spec.sim_url if is_sim(spec.model) else None, **engine)
    return model, True


@dataclass(frozen=True)
class Wiring:
    """What every component builder needs: the run's domain, spec (its protocol), LLM mode, base and deadline,
    and the answer bounds."""

    domain: DomainInstance
    spec: RunSpec
    mode: str
    deadline: float
    max_rounds: int
    max_output_tokens: int | None
    base: str  # the algorithm the components serve (refinement feedback depends on it)
    planners: PlannerPool | None = None  # the run's warm Fast Downward planners (MODEL's probes borrow them)

    @property
    def protocol(self) -> ProtocolSettings:
        return self.spec.settings.protocol


def _pddl(ctx: LlmContext, w: Wiring) -> None:
    from llmtamp.llm_planners.pddl_planner import LlmTaskPlanner

    ctx.task_planner = LlmTaskPlanner(ctx.model, ctx.counters, mode=w.mode, seed=w.spec.seed,
                                      max_rounds=w.max_rounds, protocol=w.protocol, base=w.base,
                                      max_output_tokens=w.max_output_tokens)


def _poses(ctx: LlmContext, w: Wiring) -> None:
    from llmtamp.llm_planners.sampler import build_samplers

    if not w.domain.llm_samplers:
        raise ConfigError(f"domain {w.domain.name} has no streams the POSES component can replace")
    ctx.stream_overrides = build_samplers(w.domain, ctx.model, ctx.counters, w.mode, w.spec.seed,
                                          deadline=w.deadline, protocol=w.protocol,
                                          max_output_tokens=w.max_output_tokens)


def _pddl_and_poses(ctx: LlmContext, w: Wiring) -> None:
    _pddl(ctx, w)
    _poses(ctx, w)


def _integrated(ctx: LlmContext, w: Wiring) -> None:
    from llmtamp.llm_planners.integrated import IntegratedPlanner

    planner = IntegratedPlanner(ctx.model, ctx.counters, w.domain, mode=w.mode, seed=w.spec.seed,
                                max_rounds=w.max_rounds, protocol=w.protocol, base=w.base,
                                max_output_tokens=w.max_output_tokens)
    ctx.task_planner = planner
    ctx.stream_overrides = planner.stream_overrides()


def _model(ctx: LlmContext, w: Wiring) -> None:
    from llmtamp.llm_planners.model_design import design

    ctx.problem, ctx.stream_info = design(w.domain, ctx.model, ctx.counters, w.mode, w.spec.seed, w.deadline,
                                          w.protocol, w.planners, max_refusals=w.max_rounds)


# component name (the planner name's last part) -> the builder that wires it into the run's LlmContext
BUILDERS: dict[Component, Callable[[LlmContext, Wiring], None]] = {
    Component.PDDL: _pddl,
    Component.POSES: _poses,
    Component.PDDL_POSES: _pddl_and_poses,
    Component.INTEGRATED: _integrated,
    Component.MODEL: _model,
}


def check_clock(clock: str, model: str, injected: ChatModel | None = None) -> None:
    """ConfigError for a virtual clock (llm.clock) with a model whose time cannot be skipped: anything but a
    simulated (`sim:`) model, or an injected model that is not one."""
    if clock != "virtual":
        return
    from llmtamp.sim.errormodel import is_sim

    simulated = bool(getattr(injected, "simulated", False)) if injected is not None else is_sim(model)
    if not simulated:
        what = "the injected model" if injected is not None else f"model {model!r}"
        raise ConfigError(f"setting 'llm.clock' = 'virtual' needs a simulated model (sim:...), not {what}: "
                          "a real model's answers take the time they take")


def open_context(spec: RunSpec, artifacts: Path | None, deadline: float) -> LlmContext:
    """The run's model, opened (or injected) and bound to the run: its clock (llm.clock) and deadline (no call
    starts, waits or evaluates past it) and, with artifacts, transcripts and the call ledger written as they
    happen."""
    check_clock(spec.clock, spec.model, spec.llm_model)
    model, owned = open_run_model(spec)
    model.clock = spec.clock
    model.deadline = deadline
    if artifacts is not None:  # evidence as it happens: a killed run keeps its transcripts and ledger
        model.transcript_dir = artifacts / "transcripts"
        model.ledger.log_path = artifacts / LEDGER_LOG
    return LlmContext(model, owned, artifacts=artifacts)


def wire(ctx: LlmContext, pid: PlannerId, domain: DomainInstance, spec: RunSpec, deadline: float,
         planners: PlannerPool | None = None) -> None:
    """Build the components `pid` names into `ctx` (BUILDERS). The caller holds `ctx` before this starts, so a
    wiring that fails part-way (a MODEL design whose provider died) still reports its LLM use and transcripts.
    `planners`: the run's pool, for components that plan with Fast Downward themselves (MODEL's probes)."""
    builder = BUILDERS.get(Component(pid.llm)) if pid.uses_llm else None
    if builder is None:
        raise ConfigError(f"planner {pid.name} uses no LLM")
    llm = spec.settings.llm
    templates.select(llm.prompts)  # the run's prompt set (llm.prompts; None: ours)
    builder(ctx, Wiring(domain, spec, pid.mode, deadline, llm.max_rounds, llm.output_tokens_for(ctx.model.provider),
                        pid.base, planners))
