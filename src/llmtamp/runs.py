"""The run lifecycle: one RunSpec in, one finished RunRecord out. `llmtamp solve`, the harness (its default
run function `llmtamp.runs:execute`) and the Python API (`from llmtamp import RunSpec, execute`) all run here.

`execute(spec)`: parse the planner and domain names once; take the run's deadline on the monotonic clock;
build the domain instance once; wire the LLM components (`llm_planners.factory.build` -> LlmContext); call
`llmtamp.solve` with the spec's engine settings; replay the plan in the domain's ground-truth simulator (a
plan that fails there is `invalid_plan`, never `solved`); then `finish`. Errors that end a run are typed
(`errors.RunEndingError` for provider failures and token limits, any other `LlmTampError`) and propagate
to this one place; `outcomes.py` turns them, and everything else, into the outcome.

`finish(record, spec)` stamps what a record owes to its spec (identity, profile and settings), the metrics
(flops_estimate, cost_usd), the code version, the time-limit rule, and writes plan.json; the harness calls
it too, for records the run process never returned (killed, died), so `solve --json` and a sweep report the
same record for the same run.
"""

from __future__ import annotations

import json
import logging
import resource
import time
from contextlib import nullcontext
from pathlib import Path
from typing import Any, Callable

# at module level, so the harness's forkserver preloads them and a run's scene costs milliseconds, not the
# ~1 s of imports (the planning clock and the limit start after the scene, inside the harness's grace)
import llmtamp.domains.blocked  # noqa: F401
import llmtamp.domains.packing  # noqa: F401
import llmtamp.domains.rovers  # noqa: F401
from llmtamp import metrics, outcomes
from llmtamp.algorithms.api import solve
from llmtamp.domains import make_domain
from llmtamp.errors import ConfigError, LlmTampError
from llmtamp.heartbeat import Heartbeat
from llmtamp.identity import DomainId, PlannerId
from llmtamp.llm_planners.context import LlmContext
from llmtamp.planners.pool import PlannerPool
from llmtamp.records import RunRecord, RunSpec
from llmtamp.version import code_version

log = logging.getLogger(__name__)


def plan_strings(plan: list[tuple[str, tuple]], describe: Callable[[Any], str]) -> list[str]:
    return [f"({name} {' '.join(describe(v) for v in args)})".replace(" )", ")") for name, args in plan]


def _short(value: Any) -> str:
    return value if isinstance(value, str) else repr(value)


def _fill_stats(record: RunRecord, stats: Any, sample_streams: tuple[str, ...] = ()) -> RunRecord:
    """Copy engine stats into the record; `samples_used` counts the outputs of `sample_streams` (the pose and
    configuration streams, as the reference's num_samples_used) when given, else every stream output."""
    s = stats if isinstance(stats, dict) else stats.as_dict()
    record.search_time_s = float(s.get("search_time_s", 0.0))
    record.sampling_time_s = float(s.get("sampling_time_s", 0.0))
    record.planner_calls = int(s.get("planner_calls", 0))
    record.iterations = int(s.get("iterations", 0))
    record.stream_evaluations = int(s.get("stream_evaluations", 0))
    by_stream = s.get("outputs_by_stream") or {}
    record.samples_used = (int(sum(by_stream.get(n, 0) for n in sample_streams)) if sample_streams
                           else int(s.get("samples_used", 0)))
    record.backtrack_failures = int(s.get("backtrack_failures", 0))
    return record


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def execute(spec: RunSpec, planners: PlannerPool | None = None,
            on_progress: Callable[[Any, RunRecord], None] | None = None) -> RunRecord:
    """Run `spec` in this process and return its finished record (a run-ending error becomes its outcome).

    `on_progress(stats, record)` is called with the engine's stats and the partial record (LLM counters and
    run time filled in) whenever the engine reports progress (e.g. `llmtamp.progress.ProgressLines`).
    `planners`: where the run's solves (MODEL's probes included) borrow Fast Downward; a caller that executes
    many specs in one process passes one pool, which it closes, to keep the planner warm across runs. Without
    one the run holds a pool of its own and closes it at the end, so no planner process outlives the run."""
    cpu0 = _cpu_seconds()
    try:
        pid, did = PlannerId.parse(spec.planner), DomainId.parse(spec.domain)
    except ConfigError as exc:
        return finish(outcomes.failed(f"ConfigError: {exc}"), spec)
    record = RunRecord(base=pid.base, llm=pid.llm, mode=pid.mode, k=did.k)
    with PlannerPool() if planners is None else nullcontext(planners) as pool:
        _run(spec, pid, did, record, pool, on_progress)
    # measured after the run's own pool is closed: its translator is then reaped, so its CPU counts (a caller's
    # pool keeps its translator, whose CPU is then counted when that pool closes, i.e. nowhere)
    record.cpu_time_s = _cpu_seconds() - cpu0
    return finish(record, spec)


def _clear_previous(artifacts: Path) -> None:
    """Remove what an earlier run wrote into this folder (the same --out, a retried run) and this run may not
    rewrite: its pictures of a plan this run may not find and its chat transcripts would pass for this run's."""
    stale = [artifacts / name for name in ("scene.png", "plan.png", "plan.gif")]
    stale += [p for p in (artifacts / "transcripts").glob("chat_*") if p.suffix in (".json", ".txt")]
    for path in stale:
        path.unlink(missing_ok=True)


def _run(spec: RunSpec, pid: PlannerId, did: DomainId, record: RunRecord, planners: PlannerPool,
         on_progress: Callable[[Any, RunRecord], None] | None = None) -> None:
    artifacts = Path(spec.artifacts_dir) if spec.artifacts_dir else None
    if artifacts:
        artifacts.mkdir(parents=True, exist_ok=True)
        _clear_previous(artifacts)
    heartbeat = Heartbeat.for_spec(spec)
    llm: LlmContext | None = None
    t0 = time.perf_counter()
    deadline = time.monotonic() + spec.time_limit_s  # replaced once the scene is built
    sample_streams: tuple[str, ...] = ()

    def progress(stats: Any) -> None:
        _fill_stats(record, stats, sample_streams)
        if llm is not None:
            llm.fill(record)
        record.run_time_s = time.perf_counter() - t0
        heartbeat.beat(record)
        if on_progress is not None:
            on_progress(stats, record)

    try:
        domain = make_domain(did.name, spec.seed, pid.base)
        sample_streams = tuple(domain.llm_samplers)
        if artifacts and spec.pictures:
            domain.render(artifacts / "scene.png")
        # the clock measures planning, as the paper's run time does: scene generation is not part of it, nor
        # of the limit. The run's own deadline on the monotonic clock: LLM components stop calling (and local
        # models stop evaluating) before the harness's hard kill at the limit plus its grace
        t0 = time.perf_counter()
        deadline = time.monotonic() + spec.time_limit_s
        problem, planner, overrides, stream_info = domain.problem, None, None, domain.stream_info
        if pid.uses_llm:
            from llmtamp.llm_planners.factory import open_context, wire

            llm = open_context(spec, artifacts, deadline)  # held before wiring: a failed set-up still reports
            wire(llm, pid, domain, spec, deadline, planners)
            problem = llm.problem or problem
            planner, overrides = llm.task_planner, llm.stream_overrides
            stream_info = llm.stream_info if llm.stream_info is not None else stream_info
        remaining = spec.time_limit_s - (time.perf_counter() - t0)  # LLM set-up (MODEL design) is planning time
        solution = solve(
            problem, algorithm=pid.base, max_time=max(remaining, 0.01), seed=spec.seed, planner=planner,
            stream_info=stream_info, stream_overrides=overrides,
            event_log=(artifacts / "events.jsonl") if artifacts else None, progress=progress,
            settings=spec.settings.engine, planners=planners,
        )
        _fill_stats(record, solution.stats, sample_streams)
        if solution.plan is None and llm is not None and _no_abstraction(llm):
            outcomes.no_abstraction(record, as_timeout=spec.settings.protocol.model_invalid == "timeout")
        elif solution.plan is None:
            outcomes.no_plan(record, solution.reason)
        else:
            record.plan_json = json.dumps(plan_strings(solution.plan, _short))
            record.plan_length = len(solution.plan)
            record.plan_cost = solution.cost
            sim = domain.simulate(solution.plan)
            record.valid = bool(sim.valid)
            outcomes.replayed(record, record.valid, sim.message)
            record.run_time_s = time.perf_counter() - t0  # pictures below are not planning time
            if artifacts and spec.pictures:
                domain.render(artifacts / "plan.png", solution.plan)
                domain.render_gif(artifacts / "plan.gif", solution.plan)
    except LlmTampError as exc:
        # a provider call cut off by the run's own deadline counts as the run running out of time
        outcomes.ended_by(record, exc, out_of_time=time.monotonic() >= deadline - 0.01 * spec.time_limit_s,
                          quota_is_token_limit=spec.settings.protocol.quota_error == "token_limit")
    finally:
        if llm is not None:
            llm.fill(record)
            llm.close()
    if not record.run_time_s or record.outcome not in ("solved", "invalid_plan"):
        record.run_time_s = time.perf_counter() - t0


def _no_abstraction(llm: LlmContext) -> bool:
    """MODEL without a usable abstraction (protocol.model_invalid says which outcome that is)."""
    from llmtamp.llm_planners.model_design import NO_ABSTRACTION

    return llm.problem is NO_ABSTRACTION


def finish(record: RunRecord, spec: RunSpec) -> RunRecord:
    """Stamp the spec's identity and settings (never trusted to the run function), the metrics and the code
    version, apply the time-limit rule, and write plan.json into the artifacts. Idempotent."""
    record.run_id, record.sweep_id = spec.run_id, spec.sweep_id
    # the store resumes by RunSpec.key(), so the record's key fields are the spec's, verbatim
    record.planner, record.model, record.domain, record.seed = spec.label, spec.model, spec.domain, spec.seed
    record.time_limit_s = spec.time_limit_s
    record.profile, record.settings_json = spec.settings.profile, json.dumps(spec.settings.as_flat_dict())
    try:
        pid, did = PlannerId.parse(spec.planner), DomainId.parse(spec.domain)
        record.base, record.llm, record.mode, record.k = pid.base, pid.llm, pid.mode, did.k
    except ConfigError as exc:
        outcomes.failed(f"ConfigError: {exc}", record)
    record.code_version = code_version()
    outcomes.within_limit(record, spec.time_limit_s)
    record.flops_estimate = metrics.flops_estimate(record)
    record.cost_usd = metrics.cost_usd(record)
    if spec.artifacts_dir:
        try:
            Path(spec.artifacts_dir).mkdir(parents=True, exist_ok=True)
            Path(spec.artifacts_dir, "plan.json").write_text(record.plan_json or "[]")
        except OSError as exc:  # artifacts are a convenience; the record is what counts
            log.warning("run %s: could not write artifacts: %s", spec.run_id, exc)
    return record
