"""The public problem/solve API: `from llmtamp import PDDLStreamProblem, solve`."""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from llmtamp import timebase
from llmtamp.algorithms.instrumentation import EventLog, Stats
from llmtamp.settings import RunSettings
from llmtamp.settings.engine import EngineSettings
from llmtamp.streams.adapters import StreamFn
from llmtamp.streams.deadline import user_code_deadline
from llmtamp.vocabulary import Base, names

if TYPE_CHECKING:
    from llmtamp.algorithms.run_state import PlanStep
    from llmtamp.planners.base import TaskPlanner
    from llmtamp.planners.pool import PlannerPool
    from llmtamp.streams.info import StreamInfo


@dataclass
class PDDLStreamProblem:
    """A PDDL domain, a stream file, the Python streams, and init/goal over raw Python values.

    `init` holds fact tuples like ``('AtPose', 'b1', pose)`` and ``('=', ('Dist', q1, q2), 3.0)``; `goal` is a
    tuple formula (``('and', ...)``, ``('not', f)``, ``('exists', ['?x'], f)``, ``('forall', [...], f)``, an
    atom tuple). Values are interned per run; strings that name domain constants stay constants.
    """

    domain_pddl: str
    stream_pddl: str
    stream_map: dict[str, StreamFn | Any]
    init: list[tuple]
    goal: tuple
    constant_map: dict[str, Any] = field(default_factory=dict)


@dataclass
class Solution:
    """What `solve` returns: the plan (actions with Python values; None when none was found), its cost, the
    certified facts it rests on, the run's counters (`stats`) and `reason` (solved, timeout, gave_up).

    With `replan_actions`, the plan may also hold `StreamAction(name, inputs, outputs)` steps (PDDLStream's):
    stream evaluations left to the plan's executor, whose outputs (optimistic placeholders) later actions use."""

    plan: list[PlanStep] | None
    cost: float = math.inf
    certificate: list[tuple] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    reason: str = ""  # "solved", "timeout", "gave_up"
    run_stats: Stats = field(default_factory=Stats)  # the engine's counters, typed (`stats` names them, for users)

    @property
    def solved(self) -> bool:
        return self.plan is not None

    @property
    def actions(self) -> list[tuple[str, tuple]]:
        """The plan's actions (no StreamActions; empty without a plan)."""
        from llmtamp.algorithms.run_state import StreamAction

        return [step for step in self.plan or () if not isinstance(step, StreamAction)]


ALGORITHMS = names(Base)

_PROBLEM_FIELDS = ("domain_pddl", "constant_map", "stream_pddl", "stream_map", "init", "goal")


def as_problem(problem: Any) -> PDDLStreamProblem:
    """`problem` as a PDDLStreamProblem: ours unchanged, or what a PDDLStream program builds (its `PDDLProblem`
    namedtuple, or a plain tuple in that order: domain, constant_map, stream files, stream_map, init, goal).

    PDDLStream's `stream_map='debug'` (its debug streams) is accepted only where no stream needs a callable.
    """
    from llmtamp.errors import ConfigError
    from llmtamp.streams.parser import parse_stream_files

    if isinstance(problem, PDDLStreamProblem):
        return problem
    if isinstance(problem, tuple) and len(problem) == len(_PROBLEM_FIELDS):
        fields = dict(zip(_PROBLEM_FIELDS, problem))
    elif all(hasattr(problem, f) for f in _PROBLEM_FIELDS):
        fields = {f: getattr(problem, f) for f in _PROBLEM_FIELDS}
    else:
        raise ConfigError(f"problem must be a PDDLStreamProblem or PDDLStream's 6-field PDDLProblem, got "
                          f"{type(problem).__name__}")
    if isinstance(fields["stream_map"], str):
        needing = [s.name for s in parse_stream_files(fields["stream_pddl"]).streams if s.kind != "rule"]
        if needing:
            raise ConfigError(f"stream_map={fields['stream_map']!r} (PDDLStream's debug streams) is not supported; "
                              f"give callables for: {', '.join(needing)}")
        fields["stream_map"] = {}
    fields["init"] = list(fields["init"])
    fields["constant_map"] = dict(fields["constant_map"] or {})
    return PDDLStreamProblem(**fields)


def solve(
    problem: PDDLStreamProblem | tuple,
    algorithm: str = "adaptive",
    max_time: float = 300.0,
    seed: int | None = None,
    planner: TaskPlanner | None = None,
    stream_info: dict | None = None,
    event_log: EventLog | str | Path | None = None,
    stream_overrides: dict | None = None,
    progress: Callable[[Stats], None] | None = None,
    settings: EngineSettings | None = None,
    planners: PlannerPool | None = None,
    **overrides: Any,
) -> Solution:
    """Solve a PDDLStream problem; the plan holds Python values. No plan: `plan is None` and `reason` says why.

    `problem` may also be what a PDDLStream program builds (see `as_problem`); `stream_info` values may be
    PDDLStream's StreamInfo/FunctionInfo objects (see llmtamp.streams.info.as_stream_info).

    `planner` is any llmtamp.planners.base.TaskPlanner; without one the solve borrows a warm Fast Downward from
    `planners` (a llmtamp.PlannerPool the caller owns and closes: hold one to solve repeatedly in a process
    without paying a translator start, ~0.4 s, per solve) and gives it back, or, with no pool either, starts a
    Fast Downward of its own and stops it at the end. The planner's `attach(state)` hook
    is given the RunState (object table, optimistic origins, stream instances) before the first call. `event_log` is a path for the JSONL event log.
    `stream_overrides` replaces stream callables by name (e.g. an LLM sampler). `settings` (default:
    EngineSettings()) are the algorithm's parameters; keyword `overrides` name EngineSettings fields
    (`search_sample_ratio=2`, `max_step_calls=20`, `unit_costs=True`, PDDLStream's `unit_efforts`, `max_effort`
    and `effort_weight` ...) and replace them; an unknown one or a bad value is a ConfigError naming it. `progress(stats)` is called now and then during the run. `seed` is
    recorded; domains seed their samplers themselves (the engine draws no random numbers).
    """
    from llmtamp.errors import ConfigError
    from llmtamp.planners.base import TaskPlanner
    from llmtamp.planners.pool import PlannerPool
    from llmtamp.streams.info import as_stream_info

    algorithm = algorithm.lower()
    if algorithm not in ALGORITHMS:
        raise ConfigError(f"unknown algorithm {algorithm!r}; choose from {', '.join(ALGORITHMS)}")
    engine = _engine_settings(settings, overrides)
    problem = as_problem(problem)
    stream_info = {name: as_stream_info(name, info) for name, info in (stream_info or {}).items()}
    if planner is not None and not isinstance(planner, TaskPlanner):
        raise ConfigError(f"planner must be a llmtamp.planners.base.TaskPlanner, got {type(planner).__name__}")
    if planners is not None and not isinstance(planners, PlannerPool):
        raise ConfigError(f"planners must be a llmtamp.PlannerPool, got {type(planners).__name__}")
    if planner is not None:
        with user_code_deadline(max_time):  # a stream call still running at max_time is interrupted
            return _solve(problem, algorithm, max_time, seed, planner, stream_info, event_log, stream_overrides,
                          progress, engine)
    with PlannerPool(max_idle=0) if planners is None else contextlib.nullcontext(planners) as pool:
        with pool.lend() as borrowed:
            borrowed.start()  # the translator boots while the initial facts are instantiated
            with user_code_deadline(max_time):
                return _solve(problem, algorithm, max_time, seed, borrowed, stream_info, event_log,
                              stream_overrides, progress, engine)


def _solve(problem: PDDLStreamProblem, algorithm: str, max_time: float, seed: int | None, planner: TaskPlanner,
           stream_info: dict[str, StreamInfo], event_log: EventLog | str | Path | None,
           stream_overrides: dict | None, progress: Callable[[Stats], None] | None, engine: EngineSettings) -> Solution:
    from llmtamp.algorithms.clock import Deadline
    from llmtamp.algorithms.registry import RUNNERS
    from llmtamp.algorithms.run_state import RunState

    t_start = timebase.perf_counter()
    events = event_log if isinstance(event_log, EventLog) else EventLog(event_log)
    try:
        state = RunState(problem, planner=planner, engine=engine, stream_info=stream_info, max_time=max_time,
                         events=events, stream_overrides=stream_overrides, progress=progress)
    except Deadline:  # instantiating the initial facts used up the time
        events.emit("end", reason="timeout")
        if not isinstance(event_log, EventLog):
            events.close()
        return Solution(None, math.inf, [], {"run_time_s": timebase.perf_counter() - t_start, "algorithm": algorithm, "seed": seed}, "timeout")
    planner.attach(state)  # planners that need the run's objects and values (LLM planners)
    events.emit("start", algorithm=algorithm, seed=seed, negated_tests=sorted(state.task.negated))
    reason = "gave_up"
    cand = None
    try:
        cand = RUNNERS[Base(algorithm)](state, engine)
    except Deadline:
        reason = "timeout"
    stats = state.stats.as_dict()
    stats["run_time_s"] = state.clock.elapsed()
    stats["algorithm"] = algorithm
    stats["seed"] = seed
    if cand is None:
        if state.clock.remaining() <= 0:
            reason = "timeout"
        events.emit("end", reason=reason, **{k: v for k, v in stats.items() if not isinstance(v, dict)})
        if not isinstance(event_log, EventLog):
            events.close()
        return Solution(None, math.inf, [], stats, reason, state.stats)
    plan = state.to_values(cand.plan)
    facts = state.facts.evaluations.keys() | state.facts.state_certified.keys()
    certificate = [tuple(state.table.value(a) if i else a for i, a in enumerate(f)) for f in sorted(facts)]
    events.emit("end", reason="solved", cost=cand.cost, length=len(plan))  # StreamActions count as steps
    if not isinstance(event_log, EventLog):
        events.close()
    return Solution(plan, cand.cost, certificate, stats, "solved", state.stats)



def _engine_settings(settings: EngineSettings | None, overrides: dict[str, Any]) -> EngineSettings:
    base = RunSettings(engine=settings or EngineSettings())
    if not overrides:
        return base.engine
    return base.replace({f"engine.{key}": value for key, value in overrides.items()}).engine
