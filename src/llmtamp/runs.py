"""One run: a planner on a domain instance for a seed, under a time limit, turned into a RunRecord.

This is the harness's default run function (`llmtamp.runs:execute`) and what `llmtamp solve` calls. Every
solution is replayed by the domain's ground-truth simulator; a plan that fails there is `invalid_plan`,
never `solved`.
"""

from __future__ import annotations

import json
import logging
import resource
import time
from pathlib import Path
from typing import Any

# at module level, so the harness's forkserver preloads them and a run's scene costs milliseconds, not the
# ~1 s of imports (the planning clock and the limit start after the scene, inside the harness's grace)
import llmtamp.domains.blocked  # noqa: F401
import llmtamp.domains.packing  # noqa: F401
import llmtamp.domains.rovers  # noqa: F401
from llmtamp.algorithms.api import solve
from llmtamp.domains import make_domain
from llmtamp.errors import LlmTampError, ProviderError, TokenLimitError
from llmtamp.experiments.heartbeat import Heartbeat
from llmtamp.identity import DomainId, PlannerId
from llmtamp.records import RunRecord, RunSpec

log = logging.getLogger(__name__)


def plan_strings(plan: list[tuple[str, tuple]], describe) -> list[str]:
    return [f"({name} {' '.join(describe(v) for v in args)})".replace(" )", ")") for name, args in plan]


def _short(value: Any) -> str:
    return value if isinstance(value, str) else repr(value)


def _fill_stats(record: RunRecord, stats: Any) -> RunRecord:
    s = stats if isinstance(stats, dict) else stats.as_dict()
    record.search_time_s = float(s.get("search_time_s", 0.0))
    record.sampling_time_s = float(s.get("sampling_time_s", 0.0))
    record.planner_calls = int(s.get("planner_calls", 0))
    record.iterations = int(s.get("iterations", 0))
    record.stream_evaluations = int(s.get("stream_evaluations", 0))
    record.samples_used = int(s.get("samples_used", 0))
    record.backtrack_failures = int(s.get("backtrack_failures", 0))
    return record


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def execute(spec: RunSpec) -> RunRecord:
    """Run `spec` in this process and return its record (exceptions become outcome `error`)."""
    t0 = time.perf_counter()
    cpu0 = _cpu_seconds()
    pid = PlannerId.parse(spec.planner)
    did = DomainId.parse(spec.domain)
    record = RunRecord(
        run_id=spec.run_id, sweep_id=spec.sweep_id, planner=pid.name, base=pid.base, llm=pid.llm, mode=pid.mode,
        model=spec.model if pid.uses_llm else "none", domain=did.name, k=did.k, seed=spec.seed,
        time_limit_s=spec.time_limit_s, profile=spec.settings.profile,
        settings_json=json.dumps(spec.settings.as_flat_dict()),
    )
    artifacts = Path(spec.artifacts_dir) if spec.artifacts_dir else None
    if artifacts:
        artifacts.mkdir(parents=True, exist_ok=True)
    heartbeat = Heartbeat.for_spec(spec)
    setup = None

    def progress(stats) -> None:
        _fill_stats(record, stats)
        if setup is not None:
            setup.fill(record)
        record.run_time_s = time.perf_counter() - t0
        heartbeat.beat(record)

    try:
        domain = make_domain(did.name, spec.seed, pid.base)
        # the clock measures planning, as the paper's run time does: scene generation is not part of it, nor
        # of the limit. The run's own deadline on the monotonic clock: LLM components stop calling (and local
        # models stop evaluating) before the harness's hard kill at the limit plus its grace
        t0 = time.perf_counter()
        deadline = time.monotonic() + spec.time_limit_s
        problem, planner, overrides = domain.problem, None, None
        if pid.uses_llm:
            from llmtamp.llm_planners import LlmSetup, setup_llm_planner

            # made here, so a set-up that fails part-way (MODEL design) still fills the record in `finally`
            setup = LlmSetup(artifacts=artifacts)
            setup_llm_planner(pid, domain, spec, artifacts, deadline, setup)
            problem = setup.problem or problem
            planner, overrides = setup.task_planner, setup.stream_overrides
        remaining = spec.time_limit_s - (time.perf_counter() - t0)  # LLM set-up (MODEL design) is planning time
        solution = solve(
            problem, algorithm=pid.base, max_time=max(remaining, 0.01), seed=spec.seed, planner=planner,
            stream_info=(setup.stream_info if setup is not None and setup.stream_info is not None else domain.stream_info),
            stream_overrides=overrides, event_log=(artifacts / "events.jsonl") if artifacts else None,
            progress=progress, settings=spec.settings.engine,
        )
        _fill_stats(record, solution.stats)
        if solution.plan is None:
            record.outcome = "timeout" if solution.reason == "timeout" else "gave_up"
        else:
            strings = plan_strings(solution.plan, _short)
            record.plan_json = json.dumps(strings)
            record.plan_length = len(solution.plan)
            record.plan_cost = solution.cost
            sim = domain.simulate(solution.plan)
            record.valid = bool(sim.valid)
            record.outcome = "solved" if sim.valid else "invalid_plan"
            if not sim.valid:
                record.error = sim.message[:2000]
            record.run_time_s = time.perf_counter() - t0  # pictures below are not planning time
            if artifacts and spec.pictures:
                domain.render(artifacts / "plan.png", solution.plan)
                domain.render_gif(artifacts / "plan.gif", solution.plan)
    except TokenLimitError as exc:
        record.outcome, record.error = "token_limit", str(exc)[:2000]
    except ProviderError as exc:
        # an LLM call cut off by the run's own deadline is a timeout, any other provider failure an error
        late = time.perf_counter() - t0 >= 0.99 * spec.time_limit_s
        record.outcome = "timeout" if exc.kind == "timeout" and late else "error"
        record.error = f"ProviderError: {exc}"[:2000]
    except LlmTampError as exc:
        record.outcome, record.error = "error", f"{type(exc).__name__}: {exc}"[:2000]
    finally:
        if setup is not None:
            setup.fill(record)
            setup.close()
    if not record.run_time_s or record.outcome not in ("solved", "invalid_plan"):
        record.run_time_s = time.perf_counter() - t0
    record.cpu_time_s = _cpu_seconds() - cpu0
    if record.outcome == "error" and not record.error:
        record.error = "unknown error"
    if record.outcome != "error" and record.run_time_s > spec.time_limit_s and record.outcome == "solved":
        record.outcome, record.error = "timeout", "solved after the time limit"
    return record
