"""One solver run: its compiled task, its fact store and its clock, and the planner calls, plans and checks.

The algorithms (adaptive, bilevel, focused, incremental) drive it. The parts: `task` (task.py, compiled once,
never changed), `facts` (facts.py: facts, instances, stream calls), `clock` (clock.py); levels.py builds the
optimistic task of a limit from the facts. None of it is global, so runs can execute in parallel in one
process or many.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Iterable
from typing import Any, Callable, NamedTuple

from llmtamp import timebase
from llmtamp.algorithms.clock import Clock
from llmtamp.algorithms.effort import ActionEffort
from llmtamp.algorithms.facts import FactStore
from llmtamp.algorithms.instances import Fact
from llmtamp.algorithms.instrumentation import EventLog, Stats
from llmtamp.algorithms.levels import ActiveSet
from llmtamp.algorithms.task import build_task
from llmtamp.pddl.model import And, Atom, Domain, FuncTerm, NumericFact, Param, Problem
from llmtamp.pddl.validate import ValidationResult, validate_plan
from llmtamp.planners.base import PlanResult, TaskPlanner
from llmtamp.settings.engine import EngineSettings
from llmtamp.streams.info import StreamInfo

log = logging.getLogger(__name__)
TOTAL_COST = FuncTerm("total-cost", ())


class StreamAction(NamedTuple):
    """A stream evaluation left inside a plan (PDDLStream's StreamAction; algorithms/defer.py): its stream, its
    inputs and the optimistic outputs the later actions use, to be evaluated when the plan reaches it."""

    name: str
    inputs: tuple
    outputs: tuple


PlanStep = tuple[str, tuple] | StreamAction  # an action (name, args) or a StreamAction


@dataclasses.dataclass
class Candidate:
    """A plan over real objects that passed validation (with replan_actions: also StreamActions, whose outputs
    stay optimistic)."""

    plan: list[PlanStep]
    cost: float


class RunState:
    def __init__(self, problem: Any, *, planner: TaskPlanner, engine: EngineSettings | None = None,
                 stream_info: dict[str, StreamInfo] | None = None, max_time: float = math.inf,
                 events: EventLog | None = None, stream_overrides: dict[str, Any] | None = None,
                 progress: Callable[[Stats], None] | None = None):
        """`engine` gives the settings the run itself reads (unit_costs, unit_efforts, max_effort,
        effort_weight, retract_stale, optimistic_objects, exogenous_steps, eager_tests); the algorithm's own are passed to the algorithm (registry.py)."""
        engine = engine or EngineSettings()
        self.clock = Clock(max_time)
        self.progress = progress
        self.planner = planner
        self.events = events or EventLog()
        self.stats = Stats()
        self.effort_weight = engine.effort_weight
        self.exogenous_steps = engine.exogenous_steps  # bindings.finish: exogenous results as StreamActions
        self.task, self.table = build_task(problem, stream_info=stream_info, stream_overrides=stream_overrides,
                                           unit_costs=engine.unit_costs, unit_efforts=engine.unit_efforts)
        self.facts = FactStore(
            self.task, self.table, clock=self.clock, stats=self.stats, events=self.events, progress=progress,
            max_effort=engine.max_effort, uses_effort=engine.max_effort < math.inf or engine.effort_weight is not None,
            retract_stale=engine.retract_stale, optimistic_objects=str(engine.optimistic_objects),
            unit_efforts=engine.unit_efforts, eager_tests=engine.eager_tests)

    # ---- tasks and planner calls ------------------------------------------------------------------------------
    def build_problem(self, facts: Iterable[Fact], real_only: bool = False) -> Problem:
        store = self.facts
        atoms = sorted(set(facts) | store.failed | store.constraint_facts)
        names: set[str] = set(self.task.goal_objects)
        for f in atoms:
            names.update(f[1:])
        constants = {c.name for c in store.domain.constants}
        objects = tuple(Param(n) for n in sorted(names - constants))
        init: list = [Atom(f[0], f[1:]) for f in atoms]
        metric = None
        if store.uses_costs:
            metric = ("minimize", TOTAL_COST)
            init.append(NumericFact(TOTAL_COST, 0.0))
            known = names | constants
            for key in sorted(store.numeric):
                if real_only and key not in store.numeric_real:
                    continue
                if all(a in known for a in key[1:]) and math.isfinite(store.numeric[key]):
                    init.append(NumericFact(FuncTerm(key[0], key[1:]), store.numeric[key]))
        goal = And((self.task.goal,) + tuple(store.goal_guards)) if store.goal_guards else self.task.goal
        return Problem("optimistic", store.domain.name, objects, tuple(init), goal, metric)

    def plan(self, problem: Problem, domain: Domain | None = None, active: ActiveSet | None = None) -> PlanResult:
        """One planner call; for an optimistic task (`active`) with an effort_weight, a planner that takes
        `action_costs` (Fast Downward) charges each ground action its stream effort too (effort.py)."""
        self.clock.check()
        t0 = timebase.perf_counter()
        domain = domain or self.facts.domain
        extra: dict[str, Any] = {}
        if self.effort_weight and active is not None and self.planner.takes_action_costs:
            extra["action_costs"] = ActionEffort(domain, active.achiever, self.facts.result_effort, self.effort_weight)
        result = self.planner.solve(domain, problem, time_limit=max(self.clock.remaining(), 0.01), **extra)
        self.stats.planner_calls += 1
        self.stats.planner_outcomes[result.outcome] += 1
        self.stats.search_time_s += timebase.perf_counter() - t0
        if self.progress is not None:
            self.progress(self.stats)
        self.events.emit(
            "planner", outcome=result.outcome, objects=len(problem.objects), facts=len(problem.init),
            length=len(result.plan or []), cost=result.cost, time_s=round(result.time_s, 4),
            **({"message": result.message[:500]} if result.message else {}),
        )
        if result.outcome == "error":
            log.warning("task planner error: %s", result.message[:500])
        return result

    # ---- solutions ------------------------------------------------------------------------------------------
    def real_problem(self) -> Problem:
        return self.build_problem(self.facts.evaluations.keys(), real_only=True)

    def validate(self, plan: list[tuple[str, tuple[str, ...]]], domain: Domain | None = None,
                 assumed: Iterable[Fact] = ()) -> ValidationResult:
        """The bound plan over the real facts and those fluent streams certified in the states the plan was
        bound for (a plan can name their outputs only through its own per-state steps); `assumed`: the facts of
        the stream results the plan leaves to be evaluated in it (defer.py)."""
        self.facts.evaluate_plan_costs(plan, domain or self.facts.domain)
        facts = self.facts.evaluations.keys() | self.facts.state_certified.keys() | set(assumed)
        return validate_plan(domain or self.facts.domain, self.build_problem(facts, real_only=True), plan)

    def to_values(self, plan: list[PlanStep]) -> list[PlanStep]:
        out: list[PlanStep] = []
        for step in plan:
            if isinstance(step, StreamAction):
                out.append(StreamAction(step.name, tuple(map(self.table.value, step.inputs)),
                                        tuple(map(self.table.value, step.outputs))))
                continue
            name, args = step
            action = self.task.source_domain.action(name)
            out.append((action.name if action else name, tuple(self.table.value(a) for a in args)))
        return out


__all__ = ["RunState", "Candidate", "PlanStep", "StreamAction"]
