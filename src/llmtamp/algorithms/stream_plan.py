"""From an optimistic plan to the stream plan it relies on, and the order in which to evaluate it.

The plan is replayed over the optimistic task; the explanation of every precondition and of the goal names
the static facts it needs (which optimistic results must become real, back-chained through their domains) and
the failed-test facts that must stay false (negated tests to run on the values the plan uses).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from llmtamp.algorithms.compile import FAILED_PREFIX
from llmtamp.algorithms.instances import Fact, StreamResult, substitute
from llmtamp.algorithms.objects import is_optimistic_name
from llmtamp.algorithms.levels import ActiveSet
from llmtamp.algorithms.run_state import RunState
from llmtamp.errors import ConfigError, ValidationError
from llmtamp.pddl.model import Param
from llmtamp.pddl.semantics import Evaluator, Literal, StateIndex, Universe, apply_action
from llmtamp.streams.definitions import StreamDef
from llmtamp.streams.info import StreamInfo


@dataclass(frozen=True)
class Step:
    """One stream evaluation the plan needs: `stream(inputs) -> outputs` (outputs are optimistic names)."""

    stream: StreamDef
    inputs: tuple[str, ...]
    outputs: tuple[str, ...] = ()
    fluent_facts: tuple = ()  # a fluent stream: the state's facts of its :fluents predicates where the plan uses it
    # reachieve: a real result the plan was found with (outputs real), or a passed test on such values; a
    # skeleton starts bound to it and binds it again only when a failure below depends on it
    planned: bool = field(default=False, compare=False)

    needs: tuple[str, ...] = field(init=False, repr=False, compare=False)  # inputs + fluent-fact objects
    optimistic_needs: tuple[str, ...] = field(init=False, repr=False, compare=False)  # those a binding must map

    def __post_init__(self) -> None:
        # every object the step's evaluation depends on (read on ADAPTIVE's hot path, so computed once)
        object.__setattr__(self, "needs", self.inputs + tuple(a for f in self.fluent_facts for a in f[1:]))
        object.__setattr__(self, "optimistic_needs", tuple(a for a in self.needs if is_optimistic_name(a)))

    def bound(self, mapping: dict[str, str]) -> Step:
        """The step with its inputs under `mapping` (a binding); its outputs keep their names."""
        return replace(self, inputs=tuple(mapping.get(a, a) for a in self.inputs))

    def certified(self) -> list[Fact]:
        """The facts the step certifies, over its own input and output names."""
        return substitute(self.stream.certified, dict(zip(self.stream.inputs + self.stream.outputs, self.inputs + self.outputs)))

    def domain_facts(self) -> list[Fact]:
        """The facts the step's stream needs, over its own input names."""
        return substitute(self.stream.domain, dict(zip(self.stream.inputs, self.inputs)))

    def __repr__(self) -> str:
        outs = f"->({' '.join(self.outputs)})" if self.outputs else ""
        return f"{self.stream.name}({' '.join(self.inputs)}){outs}"


@dataclass
class StreamPlan:
    steps: list[Step]
    action_plan: list[tuple[str, tuple[str, ...]]]
    first_use: dict[str, int]  # optimistic object -> index of the first action using it
    # static fact the plan uses -> index of the first action whose precondition uses it (the goal's: the plan's
    # length); what defer.py reads to find when a result is needed
    uses: dict[Fact, int] = field(default_factory=dict)
    # results left unevaluated (defer.py): (index of the first action needing them, their step), in plan order
    deferred: list[tuple[int, Step]] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.steps)


class PlanNotSupported(Exception):
    """The optimistic plan does not hold in our semantics of the optimistic task (e.g. a planner bug)."""


def extract_stream_plan(state: RunState, plan: list[tuple[str, tuple[str, ...]]], active: ActiveSet,
                        reachieve: bool = False) -> StreamPlan:
    """The stream plan of `plan`: the optimistic results its facts rest on, in dependency order. With
    `reachieve` (PDDLStream's ADAPTIVE), the real stream results its facts rest on are steps too, back to the
    initial facts: a binding may then give their outputs other values of the same instances (a skeleton found
    with two particular samples stands for any two samples of those samplers), and the tests on those values
    are steps that run again on the new ones."""
    domain = state.facts.domain
    facts = sorted(active.complexity) + sorted(state.facts.failed) + sorted(state.facts.constraint_facts)
    names = {a for f in facts for a in f[1:]} | {a for _, args in plan for a in args}
    universe = Universe(domain, [Param(n) for n in sorted(names)])
    static = StateIndex([f for f in facts if f[0] not in state.facts.fluent_preds])
    fluents = {f for f in facts if f[0] in state.facts.fluent_preds}
    blocked = frozenset(FAILED_PREFIX + n for n in state.task.negated)
    # fluent tests' and streams' failures: decided per state, by evaluation (their axioms), reported as literals
    leaves = frozenset(FAILED_PREFIX + s.name for s in state.task.streams.values() if s.fluents)
    targets: list[tuple[Fact, set[Fact], int]] = []  # (fact, the state it is used in, the action using it or -1)
    tests: list[tuple[Fact, tuple]] = []

    def collect(literals: list[Literal], state_facts: set[Fact], index: int = -1) -> None:
        for atom, truth in literals:
            if truth and atom[0] in state.facts.static_preds:
                targets.append((atom, state_facts, index))
            elif not truth and atom[0].startswith(FAILED_PREFIX):
                stream = state.task.streams[atom[0][len(FAILED_PREFIX):]]
                if stream.outputs:  # a fluent stream not failed here: its step comes with its certified fact
                    continue
                listed = set(stream.fluents)
                tests.append((atom, tuple(sorted(f for f in state_facts if f[0] in listed))))

    for i, (name, args) in enumerate(plan):
        action = domain.action(name)
        if action is None or len(action.params) != len(args):
            raise PlanNotSupported(f"step {i + 1}: unknown action ({name} {' '.join(args)})")
        ev = Evaluator(domain, universe, sorted(fluents), shared=static, blocked_predicates=blocked, leaf_predicates=leaves)
        binding = dict(zip([p.name for p in action.params], args))
        if not ev.holds(action.precondition, binding):
            raise PlanNotSupported(f"step {i + 1}: precondition of ({name} {' '.join(args)}) does not hold")
        try:
            collect(ev.explain(action.precondition, binding), fluents, i)
        except ValidationError as exc:
            raise PlanNotSupported(str(exc)) from exc
        new_state, _ = apply_action(ev, action, args, fluents)
        fluents = new_state
    ev = Evaluator(domain, universe, sorted(fluents), shared=static, blocked_predicates=blocked, leaf_predicates=leaves)
    if not ev.holds(state.task.goal, {}):
        raise PlanNotSupported("the goal does not hold at the end of the plan")
    collect(ev.explain(state.task.goal, {}), fluents)

    # back-chain the optimistic results that certify the targets (post-order = dependency order)
    steps: list[Step] = []
    done: set[int] = set()

    rebound: set[str] = set()  # real objects a binding may give other values (outputs of real steps)
    action_plan = list(plan)
    per_state: dict[tuple[int, tuple], tuple[str, ...]] = {}  # (result, state's facts) -> its outputs there

    def need_in_state(r: StreamResult, state_facts: set[Fact], index: int) -> None:
        """A fluent stream's result used in a state: a step per state (PDDLStream's convert_fluent_streams). Its
        first state keeps the result's outputs; another state gets fresh ones, renamed in the action there."""
        listed = set(r.stream.fluents)
        facts = tuple(sorted(f for f in state_facts if f[0] in listed))
        if (id(r), facts) in per_state:
            outputs = per_state[(id(r), facts)]
        else:
            fresh = any(key[0] == id(r) for key in per_state)
            outputs = tuple(state.table.new_optimistic(r.stream.name, p) for p in r.stream.outputs) if fresh \
                else r.outputs
            per_state[(id(r), facts)] = outputs
            for d in r.domain_facts():
                need(d)
            steps.append(Step(r.stream, r.instance.inputs, outputs, facts))
        if outputs != r.outputs:
            if index < 0:
                raise PlanNotSupported(f"the goal uses {r} in a state other than the plan's")
            rename = dict(zip(r.outputs, outputs))
            name, args = action_plan[index]
            action_plan[index] = (name, tuple(rename.get(a, a) for a in args))

    def need(fact: Fact, use: tuple[set[Fact], int] | None = None) -> None:
        if fact in state.facts.evaluations and state.facts.evaluations[fact] <= active.limit:
            real = state.facts.real_achiever.get(fact) if reachieve else None
            if real is None or real.stream.fluents or real.stream.kind == "rule" or id(real) in done:
                return  # an initial (or wild) fact, a rule's (its facts are not checked again), or taken
            done.add(id(real))
            for d in real.domain_facts():
                need(d)
            steps.append(Step(real.stream, real.instance.inputs, real.outputs, planned=True))
            rebound.update(real.outputs)
            return
        r = active.achiever.get(fact)
        if r is None:
            if fact in state.facts.evaluations:
                return
            raise PlanNotSupported(f"no achiever for {fact}")
        if r.stream.fluents:
            if use is None:  # task.py refuses such programs
                raise PlanNotSupported(f"{fact} of the fluent stream {r.stream.name} is needed outside an action")
            need_in_state(r, *use)
            return
        if id(r) in done:
            return
        done.add(id(r))
        for d in r.domain_facts():
            need(d)
        steps.append(Step(r.stream, r.instance.inputs, r.outputs))

    for fact, used_in, index in targets:
        need(fact, (used_in, index))
    seen_tests: set = set()
    by_failed = {FAILED_PREFIX + n: state.task.streams[n] for n in state.task.negated}
    for atom, state_facts in tests:
        stream = by_failed[atom[0]]
        step = Step(stream, atom[1:], (), state_facts if stream.fluents else ())
        if (atom, step.fluent_facts) in seen_tests:
            continue
        seen_tests.add((atom, step.fluent_facts))
        if all(state.facts.is_real(a) for a in step.needs):
            inst = state.facts.instance_for(step, {})
            if inst.num_calls and inst.successes:
                if not any(a in rebound for a in step.needs):
                    continue  # already evaluated and passed (on values no binding will change)
                step = Step(stream, step.inputs, (), step.fluent_facts, planned=True)
        for f in _domain_of(stream, step.inputs):
            need(f)
        steps.append(step)
    first_use: dict[str, int] = {}
    for i, (_, args) in enumerate(action_plan):
        for a in args:
            if state.table.is_optimistic(a):
                first_use.setdefault(a, i)
    uses: dict[Fact, int] = {}
    for fact, _, index in targets:
        at = index if index >= 0 else len(action_plan)
        uses[fact] = min(at, uses.get(fact, at))
    return StreamPlan(steps, action_plan, first_use, uses)


def _domain_of(stream: StreamDef, inputs: tuple[str, ...]) -> list[Fact]:
    m = dict(zip(stream.inputs, inputs))
    return [(a.pred,) + tuple(m.get(t, t) for t in a.args) for a in stream.domain]


STREAM_ORDERS = ("ratio", "fail_first")


def order_stream_plan(steps: list[Step], info: dict[str, StreamInfo], order: str = "ratio") -> list[Step]:
    """Dependency order, choosing among ready steps the one with the lowest overhead / P(failure).

    That ratio rule is the optimal order for independent tests with fixed costs, so cheap and likely-to-fail
    steps (collision tests) run first and expensive ones (motion planning) last. It leaves samplers of equal
    ratio in plan order, so on Packing two plate poses that may collide are sampled a whole pick-and-place
    apart, and a failed test between them re-binds (and re-calls IK and collision tests for) every step in
    between. `fail_first` breaks those ties by the pairwise tests a sampler completes: tests, with a declared
    p_success, between its outputs and those of an earlier instance of the same stream (two objects'
    placements). First the sampler whose least likely such test is least likely to pass, then the lowest
    product of their p_success; so values tested against each other are sampled next to each other, as a CSP
    solver picks the most constrained variable first. Other ties, and every tie of a program that declares
    no test's p_success, keep the ratio order.
    """
    if order not in STREAM_ORDERS:
        raise ConfigError(f"unknown stream order {order!r} (expected one of {', '.join(STREAM_ORDERS)})")
    produced_by: dict[str, int] = {}
    for i, s in enumerate(steps):
        for o in s.outputs:
            produced_by[o] = i
    preds = [{produced_by[a] for a in s.needs if a in produced_by} for s in steps]
    remaining = set(range(len(steps)))
    done: set[int] = set()
    result: list[Step] = []

    def ratio(i: int) -> float:
        st = info.get(steps[i].stream.name, StreamInfo())
        p = st.p_success * (1e-6 if not steps[i].stream.outputs else 1.0)  # tests: assume they may well fail
        fail = max(1.0 - p, 1e-9)
        return st.overhead / fail

    declared_tests = [j for j, s in enumerate(steps) if not s.stream.outputs and s.stream.name in info] \
        if order == "fail_first" else []

    def readied_tests(i: int) -> tuple[float, float]:
        """(lowest, product) of the declared p_success of the tests that step `i` makes ready and that also
        need the outputs of an earlier step of the same stream."""
        lowest = product = 1.0
        if steps[i].stream.outputs:
            name = steps[i].stream.name
            for j in declared_tests:
                if j in remaining and i in preds[j] and len(preds[j] - done) == 1 \
                        and any(steps[k].stream.name == name for k in preds[j] if k != i):
                    p = info[steps[j].stream.name].p_success
                    lowest = min(lowest, p)
                    product *= p
        return lowest, product

    while remaining:
        ready = [i for i in remaining if preds[i] <= done]
        best = min(ready, key=lambda i: (ratio(i), readied_tests(i), i))
        result.append(steps[best])
        done.add(best)
        remaining.remove(best)
    return result
