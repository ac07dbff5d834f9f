"""The run lifecycle: one RunSpec in, one RunRecord out. `llmtamp solve` and the Python API (`from llmtamp import
RunSpec, execute`) call `execute`, the harness its default run function `llmtamp.runs:run`; both run here.

`run(spec)`: take the planner and domain identities the spec holds (parsed where the names entered: the CLI, the
sweep spec, RunSpec itself); take the run's deadline on its time base (`timebase`: the monotonic clock plus the
simulated LLM latency a virtual clock adds); build the domain instance once (`domains.make_domain`); wire the
LLM components (`llm_planners.factory.open_context` -> LlmContext, then `factory.wire`); call `llmtamp.solve` with the spec's engine settings; replay the plan in the domain's
ground-truth simulator (a plan that fails there is `invalid_plan`, never `solved`). Errors that end a run are
typed (`errors.RunEndingError` for provider failures and token limits, any other `LlmTampError`) and propagate
to this one place; `outcomes.py` turns them, and everything else, into the outcome.

`execute(spec)` is `run` then `finish.finish` (identity, settings, metrics, code version, time-limit rule,
plan.json). The harness finishes the records of its run processes itself, once, as it does for runs that never
returned, so `solve --json` and a sweep report the same record for the same run.
"""

from __future__ import annotations

import json
import resource
from contextlib import nullcontext
from pathlib import Path
from typing import Any, Callable

# at module level, so the harness's forkserver preloads them and a run's scene costs milliseconds, not the
# ~1 s of imports (the planning clock and the limit start after the scene, inside the harness's grace); the
# algorithms and LLM planners too (~0.1 s a run otherwise; the models' SDKs: `llm.models.preload_modules`)
import llmtamp.algorithms.registry  # noqa: F401
import llmtamp.domains.blocked  # noqa: F401
import llmtamp.domains.packing  # noqa: F401
import llmtamp.domains.rovers  # noqa: F401
import llmtamp.llm_planners.integrated  # noqa: F401
import llmtamp.llm_planners.pddl_planner  # noqa: F401
import llmtamp.llm_planners.sampler  # noqa: F401
from llmtamp import outcomes, timebase
from llmtamp.algorithms.api import solve
from llmtamp.algorithms.instrumentation import Stats
from llmtamp.domains import make_domain
from llmtamp.errors import LlmTampError
from llmtamp.finish import finish
from llmtamp.heartbeat import Heartbeat
from llmtamp.llm_planners.context import LlmContext
from llmtamp.planners.pool import PlannerPool
from llmtamp.records import RunRecord, RunSpec


def plan_strings(plan: list[tuple[str, tuple]], describe: Callable[[Any], str]) -> list[str]:
    return [f"({name} {' '.join(describe(v) for v in args)})".replace(" )", ")") for name, args in plan]


def _short(value: Any) -> str:
    return value if isinstance(value, str) else repr(value)


def _fill_stats(record: RunRecord, stats: Stats, sample_streams: tuple[str, ...] = ()) -> RunRecord:
    """Copy engine stats into the record; `samples_used` counts the outputs of `sample_streams` (the pose and
    configuration streams, as the reference's num_samples_used) when given, else every stream output."""
    record.search_time_s = stats.search_time_s
    record.sampling_time_s = stats.sampling_time_s
    record.planner_calls = stats.planner_calls
    record.iterations = stats.iterations
    record.stream_evaluations = stats.stream_evaluations
    record.samples_used = (sum(stats.outputs_by_stream[n] for n in sample_streams) if sample_streams
                           else stats.samples_used)
    record.backtrack_failures = stats.backtrack_failures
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
    return finish(run(spec, planners, on_progress), spec)


def run(spec: RunSpec, planners: PlannerPool | None = None,
        on_progress: Callable[[Any, RunRecord], None] | None = None) -> RunRecord:
    """`execute` without `finish`: the harness's default run function (the harness finishes every record once)."""
    cpu0 = _cpu_seconds()
    record = RunRecord(base=spec.planner.base, llm=spec.planner.llm, mode=spec.planner.mode, k=spec.domain.k)
    with PlannerPool() if planners is None else nullcontext(planners) as pool:
        _lifecycle(spec, record, pool, on_progress)
    # measured after the run's own pool is closed: its translator is then reaped, so its CPU counts (a caller's
    # pool keeps its translator, whose CPU is then counted when that pool closes, i.e. nowhere)
    record.cpu_time_s = _cpu_seconds() - cpu0
    return record


def _clear_previous(artifacts: Path) -> None:
    """Remove what an earlier run wrote into this folder (the same --out, a retried run) and this run may not
    rewrite: its pictures of a plan this run may not find and its chat transcripts would pass for this run's."""
    stale = [artifacts / name for name in ("scene.png", "plan.png", "plan.gif")]
    stale += [p for p in (artifacts / "transcripts").glob("chat_*") if p.suffix in (".json", ".txt")]
    for path in stale:
        path.unlink(missing_ok=True)


def _lifecycle(spec: RunSpec, record: RunRecord, planners: PlannerPool,
               on_progress: Callable[[Any, RunRecord], None] | None = None) -> None:
    pid = spec.planner
    artifacts = Path(spec.artifacts_dir) if spec.artifacts_dir else None
    if artifacts:
        artifacts.mkdir(parents=True, exist_ok=True)
        _clear_previous(artifacts)
    heartbeat = Heartbeat.for_spec(spec)
    llm: LlmContext | None = None
    t0 = timebase.perf_counter()
    deadline = timebase.monotonic() + spec.time_limit_s  # replaced once the scene is built
    sample_streams: tuple[str, ...] = ()

    def progress(stats: Stats) -> None:
        _fill_stats(record, stats, sample_streams)
        if llm is not None:
            llm.fill(record)
        record.run_time_s = timebase.perf_counter() - t0
        heartbeat.beat(record)
        if on_progress is not None:
            on_progress(stats, record)

    try:
        domain = make_domain(spec.domain, spec.seed, pid.base)
        sample_streams = tuple(domain.llm_samplers)
        if artifacts and spec.pictures:
            domain.render(artifacts / "scene.png")
        # the clock measures planning, as the paper's run time does: scene generation is not part of it, nor
        # of the limit. The run's own deadline on its time base: LLM components stop calling (and local
        # models stop evaluating) before the harness's hard kill at the limit plus its grace
        t0 = timebase.perf_counter()
        deadline = timebase.monotonic() + spec.time_limit_s
        problem, planner, overrides, stream_info = domain.problem, None, None, domain.stream_info
        if pid.uses_llm:
            from llmtamp.llm_planners.factory import open_context, wire

            llm = open_context(spec, artifacts, deadline)  # held before wiring: a failed set-up still reports
            wire(llm, pid, domain, spec, deadline, planners)
            problem = llm.problem or problem
            planner, overrides = llm.task_planner, llm.stream_overrides
            stream_info = llm.stream_info if llm.stream_info is not None else stream_info
        remaining = spec.time_limit_s - (timebase.perf_counter() - t0)  # LLM set-up (MODEL design) is planning time
        solution = solve(
            problem, algorithm=pid.base, max_time=max(remaining, 0.01), seed=spec.seed, planner=planner,
            stream_info=stream_info, stream_overrides=overrides,
            event_log=(artifacts / "events.jsonl") if artifacts else None, progress=progress,
            settings=spec.settings.engine, planners=planners,
        )
        _fill_stats(record, solution.run_stats, sample_streams)
        if solution.plan is None and llm is not None and _no_abstraction(llm):
            outcomes.no_abstraction(record, as_timeout=spec.settings.protocol.model_invalid == "timeout")
        elif solution.plan is None:
            outcomes.no_plan(record, solution.reason)
        else:
            actions = solution.actions
            record.plan_json = json.dumps(plan_strings(actions, _short))
            record.plan_length = len(actions)
            record.plan_cost = solution.cost
            if len(actions) < len(solution.plan):  # engine.replan_actions left stream evaluations in the plan
                record.valid = False
                outcomes.replayed(record, False, "the plan leaves stream evaluations to its executor "
                                                 "(engine.replan_actions); the domain's simulator cannot run it")
            else:
                sim = domain.simulate(actions)
                record.valid = bool(sim.valid)
                outcomes.replayed(record, record.valid, sim.message)
            record.run_time_s = timebase.perf_counter() - t0  # pictures below are not planning time
            if artifacts and spec.pictures:
                domain.render(artifacts / "plan.png", actions)
                domain.render_gif(artifacts / "plan.gif", actions)
    except LlmTampError as exc:
        # a provider call cut off by the run's own deadline counts as the run running out of time
        outcomes.ended_by(record, exc, out_of_time=timebase.monotonic() >= deadline - 0.01 * spec.time_limit_s,
                          quota_is_token_limit=spec.settings.protocol.quota_error == "token_limit")
    finally:
        if llm is not None:
            llm.fill(record)
            llm.close()
    if not record.run_time_s or record.outcome not in ("solved", "invalid_plan"):
        record.run_time_s = timebase.perf_counter() - t0


def _no_abstraction(llm: LlmContext) -> bool:
    """MODEL without a usable abstraction (protocol.model_invalid says which outcome that is)."""
    from llmtamp.llm_planners.model_design import NO_ABSTRACTION

    return llm.problem is NO_ABSTRACTION
