"""Binding a stream plan: mapping its optimistic objects to real ones, one stream call at a time."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from llmtamp.algorithms.defer import exogenous_steps
from llmtamp.algorithms.instances import Fact, StreamInstance, substitute
from llmtamp.algorithms.run_state import Candidate, PlanStep, RunState, StreamAction
from llmtamp.algorithms.stream_plan import Step, StreamPlan


@dataclass
class Skeleton:
    plan: StreamPlan
    index: int  # creation order
    cost: float
    affected: list[set[int]] = field(default_factory=list)  # step -> later steps that depend on its outputs
    prebound: int = 0  # leading steps the plan was found with (reachieve): the first dive starts below them
    # PDDLStream's binding complexity (see Binding.complexity): per step, the largest complexity of the real
    # facts its domain needs, and the earlier steps whose results it needs (set by `rest_on`)
    preimage: list[int] = field(default_factory=list)
    incoming: list[list[int]] = field(default_factory=list)
    _rows: list[tuple[int, tuple[int, ...], bool]] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        steps = self.plan.steps
        while self.prebound < len(steps) and steps[self.prebound].planned:
            self.prebound += 1
        producer = {o: i for i, s in enumerate(steps) for o in s.outputs}
        users: list[set[int]] = [set() for _ in steps]  # step -> later steps with it among their inputs
        readers: list[set[int]] = [set() for _ in steps]  # ... or among the objects of their fluent facts
        for j, s in enumerate(steps):
            for a in s.inputs:
                if a in producer:
                    users[producer[a]].add(j)
            for a in s.needs:
                if a in producer:
                    readers[producer[a]].add(j)
        # A fluent step depends on the outputs its state's facts name (a motion fails where an earlier
        # placement blocks it): a failure there makes that placement worth resampling, as in the reference,
        # whose compute_affected_downstream reads every input object of an instance, fluent facts included.
        self.affected = [set() for _ in steps]
        for i in reversed(range(len(steps))):
            acc = {i}
            for j in readers[i]:
                acc |= self.affected[j]
            self.affected[i] = acc
        self.incoming = [sorted(j for j in range(i) if i in users[j]) for i in range(len(steps))]
        self.preimage = [0] * len(steps)

    def rest_on(self, complexity_of: Callable[[Fact], int | None]) -> None:
        """Record the complexity of the real facts each step's domain needs (None: not real, a plan's result)."""
        for i, s in enumerate(self.plan.steps):
            mapping = dict(zip(s.stream.inputs, s.inputs))
            known = [complexity_of(f) for f in substitute(s.stream.domain, mapping)]
            self.preimage[i] = max((c for c in known if c is not None), default=0)
        self._rows = None

    def complexity_rows(self) -> list[tuple[int, tuple[int, ...], bool]]:
        """Per step, what Binding.complexity reads (its preimage's complexity, the steps it needs, whether its
        stream has outputs), built once: that loop runs for every queued binding of a complexity pass."""
        if self._rows is None:
            self._rows = [(self.preimage[i], tuple(self.incoming[i]), bool(s.stream.outputs))
                          for i, s in enumerate(self.plan.steps)]
        return self._rows


@dataclass(slots=True, eq=False)
class Binding:
    """One partial binding of a skeleton's stream plan. A queue holds millions of them on a hard packing-5 seed,
    most never visited, so a binding keeps only what its own step bound and the call that gave it; its whole
    mapping is built (and kept) when it is first read, and its history is read through its ancestors."""

    skeleton: Skeleton
    depth: int  # number of steps already bound
    bound: tuple[tuple[str, str], ...] = ()  # what the parent's step bound: (optimistic object, value)
    calls: int = 0  # results of the current step's instance already turned into children
    visits: int = 0
    attempts: int = 0  # sum of call indices used so far: how far down the generators this binding went
    parent: "Binding | None" = None
    call_index: int = 0  # the call of the parent step's instance that gave `bound`
    has_children: bool = False
    flagged: bool = False  # a failure below, at a step that depends on this step's outputs, since last visit
    instance: StreamInstance | None = None  # the current step's instance under `mapping`, found on the first visit
    _mapping: dict[str, str] | None = field(default=None, repr=False)
    _complexity: tuple[int, int] | None = field(default=None, repr=False)  # (calls drawn, complexity) last computed
    # a lower bound of `complexity` from the bound steps alone (their calls + 1), kept from the parent in O(1):
    # a pass skips a binding beyond its limit without the whole plan's sum (PDDLStream's `check_complexity`)
    floor: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        p = self.parent
        if p is not None:
            p.has_children = True
            self.floor = max(p.floor, self.call_index + 1) if p.step().stream.outputs else p.floor

    @property
    def mapping(self) -> dict[str, str]:
        """Every optimistic object bound so far -> its value."""
        if self._mapping is None:
            m = dict(self.parent.mapping) if self.parent is not None else {}
            m.update(self.bound)
            self._mapping = m
        return self._mapping

    @property
    def history(self) -> tuple[int, ...]:
        """Per bound step, the call of its instance that gave the value bound."""
        calls = []
        b: Binding | None = self
        while b is not None and b.parent is not None:
            calls.append(b.call_index)
            b = b.parent
        return tuple(reversed(calls))

    def complexity(self) -> int:
        """PDDLStream's binding complexity (skeleton.py `compute_complexity`): per step, the largest complexity
        its domain rests on (real facts, earlier steps) plus, for a stream with outputs, its calls + 1 — a bound
        step's the call that gave its value, the current step's the calls it has drawn from, a later step's none;
        the largest over the plan. It grows with every call a binding draws, so a pass within a limit ends.
        Only the current step's calls change once a binding exists, so the value is kept until they do (as
        PDDLStream keeps it until `update_bindings`): a complexity pass reads every queued binding, and recomputing
        each one's whole plan every pass was most of engineered ADAPTIVE's time on packing-5."""
        drawn = self.calls_drawn()
        if self._complexity is not None and self._complexity[0] == drawn:
            return self._complexity[1]
        rows = self.skeleton.complexity_rows()
        history, depth = self.history, self.depth
        c = [0] * len(rows)
        for i, (level, incoming, outputs) in enumerate(rows):
            for j in incoming:
                if c[j] > level:
                    level = c[j]
            if outputs:
                level += (history[i] if i < depth else drawn if i == depth else 0) + 1
            c[i] = level
        value = max(c, default=0)
        self._complexity = (drawn, value)
        return value

    def calls_drawn(self) -> int:
        """Calls of the current step's instance this binding has used: those whose results it took, or all of
        them once it took every result (a call that gave nothing still counts, as PDDLStream's `calls`)."""
        inst = self.instance
        if inst is None:
            return 0
        results = inst.all_results()
        return results[self.calls].call_index if self.calls < len(results) else inst.num_calls

    def exhausted(self) -> bool:
        """Whether this binding was visited and has taken every result its step's instance will ever give (an
        enumerated instance: a test, a finite sampler). A visit can still flag its ancestors (`report_failure`)."""
        inst = self.instance
        return self.visits > 0 and inst is not None and inst.enumerated and self.calls >= len(inst.all_results())

    def worth_resampling(self) -> bool:
        """Only if something below it failed at a step that depends on this step's outputs.

        Resampling a step whose outputs the failure does not depend on would only multiply the bindings of
        independent steps (the reference's check_downstream). Failures mark their ancestors as they happen
        (`report_failure`), so this check is O(1).
        """
        return not self.has_children or self.flagged

    def report_failure(self, any_step: bool = False) -> None:
        """Flag the ancestors whose outputs this binding's step depends on (all of them with `any_step`,
        e.g. for a fully bound plan that failed validation)."""
        depth = self.depth
        a = self.parent
        while a is not None:
            if any_step or depth in self.skeleton.affected[a.depth]:
                a.flagged = True
            a = a.parent

    @property
    def done(self) -> bool:
        return self.depth >= len(self.skeleton.plan.steps)

    def step(self) -> Step:
        return self.skeleton.plan.steps[self.depth]


def bind_action_plan(plan: StreamPlan, mapping: dict[str, str]) -> list[tuple[str, tuple[str, ...]]]:
    return [(name, tuple(mapping.get(a, a) for a in args)) for name, args in plan.action_plan]


def finish(state: RunState, plan: StreamPlan, mapping: dict[str, str]) -> Candidate | None:
    """Validate the fully bound plan against the real facts (and those its deferred results will certify, on
    their optimistic outputs); None (and an event) if it does not hold. The deferred results go into the plan as
    StreamActions before the first action needing them, and the results of exogenous streams the plan rests on
    before the first action where their fluent conditions hold (defer.py)."""
    real_plan = bind_action_plan(plan, mapping)
    waiting = {o for _, s in plan.deferred for o in s.outputs}
    if any(not state.facts.is_real(a) and a not in waiting for _, args in real_plan for a in args):
        state.events.emit("unbound_plan", plan=[f"({n} {' '.join(a)})" for n, a in real_plan])
        return None
    bound = [(at, s.bound(mapping)) for at, s in plan.deferred]
    deferred = [(at, StreamAction(s.stream.name, s.inputs, s.outputs)) for at, s in bound]
    assumed = [f for _, s in bound for f in s.certified()]
    result = state.validate(real_plan, assumed=assumed)
    if not result.valid:
        state.events.emit("invalid_bound_plan", reason=result.message)
        return None
    cost = result.cost if result.cost is not None else float(len(real_plan))
    waits = {step for _, step in deferred}
    inserted = [(at, step) for at, step in exogenous_steps(state, real_plan, assumed) if step not in waits] + deferred
    if not inserted:
        return Candidate(list(real_plan), cost)
    combined: list[PlanStep] = []
    for i, action in enumerate(real_plan + [None]):
        combined += [step for at, step in inserted if at == i]
        if action is not None:
            combined.append(action)
    return Candidate(combined, cost)
