"""Deferred stream evaluation: results a plan needs only after a replanning action stay unevaluated (PDDLStream's
`replan_actions` with `StreamInfo(defer_fn=...)`, scheduling/plan_streams.py `recover_stream_plan`).

The replan step is one past the plan's first action named in `replan_actions` (one past the plan when there is
none, so nothing waits), or, if earlier, the first action before which the fluent conditions of an exogenous
result the plan rests on hold (PDDLStream's first_from_stream: there defer functions matter without replan
actions too). Each result of the stream plan gets the index of the first action that needs it: of the
first action whose precondition uses a fact it certifies, or that needs it through the results resting on it (the
goal counts as the action after the last); a result its defer function does not let wait needs it at once (0).
Then, in dependency order, a result needed at once, or whose defer function refuses it given the optimistic objects
bound so far, makes itself and every result it rests on needed at once, and binds their own (refined) outputs.
Those needed at or after the replan step are left out of the evaluation: the returned plan holds each as a
`StreamAction(name, inputs, outputs)` before the first action needing it, its outputs left optimistic in the later
actions, for the caller to evaluate when the plan reaches it.

Negated tests, fluent streams, results the plan was found with (reachieve) and cost functions are always
evaluated (PDDLStream does not defer negated tests or functions either, and evaluates fluent streams eagerly).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Collection, Iterable

from llmtamp.algorithms.compile import FAILED_PREFIX
from llmtamp.algorithms.exogenous import FUTURE_PREFIX, RECORD_PREFIX
from llmtamp.algorithms.instances import Fact, substitute
from llmtamp.algorithms.run_state import RunState, StreamAction
from llmtamp.algorithms.stream_plan import Step, StreamPlan
from llmtamp.errors import ConfigError, ValidationError
from llmtamp.pddl.model import Param
from llmtamp.pddl.semantics import Evaluator, StateIndex, Universe, apply_action
from llmtamp.streams.defer import DeferQuery


def check_replan_actions(state: RunState, replan_actions: Collection[str]) -> frozenset[str]:
    """`replan_actions` as the domain's action names; a name no action has is a ConfigError naming it."""
    names = {a.name.lower() for a in state.task.source_domain.actions}
    wanted = frozenset(str(a).lower() for a in replan_actions)
    unknown = sorted(wanted - names)
    if unknown:
        raise ConfigError(f"engine.replan_actions: no action {', '.join(unknown)} in the domain "
                          f"(actions: {', '.join(sorted(names))})")
    return wanted


def defer_results(state: RunState, sp: StreamPlan, replan_actions: frozenset[str]) -> None:
    """Move the results of `sp` that may wait past the replan step from `sp.steps` to `sp.deferred`."""
    if not sp.steps or not (replan_actions or state.task.exogenous):
        return
    n = len(sp.action_plan)
    replan_step = min([i + 1 for i, (name, _) in enumerate(sp.action_plan) if name in replan_actions] or [n + 1])
    steps = sp.steps
    if state.task.exogenous:  # PDDLStream: the first step where an exogenous result applies is a replan step too
        assumed = [f for s in steps for f in s.certified()]
        replan_step = min([replan_step] + [at for at, _ in _first_steps(state, sp.action_plan, assumed) if at > 0])
    if replan_step > n:
        return

    def deferrable(s: Step, bound: Collection[str] = frozenset()) -> bool:
        info = state.task.info.get(s.stream.name)
        if info is None or info.defer_fn is None or s.planned or s.stream.fluents or s.fluent_facts \
                or s.stream.kind not in ("stream", "test") or s.stream.name in state.task.negated:
            return False
        refined = not any(state.table.is_shared(o) for o in s.outputs)
        return bool(info.defer_fn(DeferQuery(s.stream.name, s.stream.inputs, s.inputs, refined), bound_objects=bound))

    latest = [0] * len(steps)
    needed_at = dict(sp.uses)
    for i in reversed(range(len(steps))):  # consumers come after their producers
        s = steps[i]
        at = min((needed_at.get(f, math.inf) for f in s.certified()), default=math.inf)
        latest[i] = int(at) if math.isfinite(at) and deferrable(s) else 0
        for d in s.domain_facts():
            needed_at[d] = min(latest[i], needed_at.get(d, latest[i]))

    producer = {o: i for i, s in enumerate(steps) for o in s.outputs}
    bound: set[str] = set()
    for i, s in enumerate(steps):
        if latest[i] == 0 or not deferrable(s, bound):
            for j in _ancestors(i, steps, producer) | {i}:
                latest[j] = 0
                bound.update(o for o in steps[j].outputs if not state.table.is_shared(o))
    keep = [s for i, s in enumerate(steps) if latest[i] < replan_step]
    if len(keep) == len(steps):
        return
    sp.deferred = sorted(((latest[i], s) for i, s in enumerate(steps) if latest[i] >= replan_step),
                         key=lambda pair: pair[0])
    sp.steps = keep
    state.events.emit("deferred", replan_step=replan_step, results=[f"{at}:{s!r}" for at, s in sp.deferred])


def _ancestors(i: int, steps: list[Step], producer: dict[str, int]) -> set[int]:
    out: set[int] = set()
    todo = [i]
    while todo:
        for a in steps[todo.pop()].needs:
            j = producer.get(a)
            if j is not None and j not in out:
                out.add(j)
                todo.append(j)
    return out


def exogenous_steps(state: RunState, plan: list[tuple[str, tuple[str, ...]]],
                    assumed: Iterable[Fact] = ()) -> list[tuple[int, StreamAction]]:
    """The results of exogenous streams (exogenous.py) a bound plan rests on, each with the index of the action
    before which its fluent conditions first hold (and those of the results it rests on): PDDLStream's
    `first_from_stream`, where it puts them in the plan as StreamActions. One applicable from the start comes
    first (PDDLStream leaves those out), so the plan names every evaluation that depends on its states."""
    if not state.exogenous_steps:
        return []
    return _first_steps(state, plan, assumed)


def _first_steps(state: RunState, plan: list[tuple[str, tuple[str, ...]]],
                 assumed: Iterable[Fact]) -> list[tuple[int, StreamAction]]:
    """`exogenous_steps` whatever engine.exogenous_steps says (the replan step of defer_results reads it)."""
    if not state.task.exogenous:
        return []
    store = state.facts
    facts = sorted(store.evaluations.keys() | store.state_certified.keys() | set(assumed)) + sorted(store.failed)
    names = {a for f in facts for a in f[1:]} | {a for _, args in plan for a in args}
    universe = Universe(store.domain, [Param(n) for n in sorted(names)])
    static = StateIndex([f for f in facts if f[0] not in store.fluent_preds])
    fluents = {f for f in facts if f[0] in store.fluent_preds}
    blocked = frozenset(FAILED_PREFIX + n for n in state.task.negated)
    states: list[set[Fact]] = []
    used: dict[Fact, None] = {}  # the records the plan's preconditions and goal rest on, in order of use
    for name, args in plan:
        states.append(fluents)
        action = store.domain.action(name)
        if action is None:
            return []
        ev = Evaluator(store.domain, universe, sorted(fluents), shared=static, blocked_predicates=blocked)
        binding = dict(zip([p.name for p in action.params], args))
        try:
            used.update((atom, None) for atom, truth in ev.explain(action.precondition, binding)
                        if truth and atom[0].startswith(RECORD_PREFIX))
        except ValidationError:
            return []
        fluents, _ = apply_action(ev, action, args, fluents)
    states.append(fluents)
    ev = Evaluator(store.domain, universe, sorted(fluents), shared=static, blocked_predicates=blocked)
    with contextlib.suppress(ValidationError):
        used.update((atom, None) for atom, truth in ev.explain(state.task.goal, {})
                    if truth and atom[0].startswith(RECORD_PREFIX))
    earliest: dict[Fact, int] = {}

    def first(record: Fact) -> int:
        if record in earliest:
            return earliest[record]
        s = state.task.streams[record[0][len(RECORD_PREFIX):]]
        b = dict(zip(s.inputs + s.outputs, record[1:]))
        after = 0
        for d in s.domain:  # the results it rests on (their fut--P facts) come first
            if d.pred.startswith(FUTURE_PREFIX):
                fact = (d.pred,) + tuple(b.get(t, t) for t in d.args)
                producer = next((r for r in used if r != record and fact in _future_facts(state, r)), None)
                if producer is not None:
                    after = max(after, first(producer))
        conditions = substitute(state.task.exogenous[s.name], b)
        at = next((i for i in range(after, len(states)) if all(c in states[i] for c in conditions)), after)
        earliest[record] = at  # set after the results it rests on: `earliest` lists producers first
        return at

    for record in used:
        first(record)
    out = []
    for record, at in earliest.items():
        n = len(state.task.streams[record[0][len(RECORD_PREFIX):]].inputs)
        out.append((at, StreamAction(record[0][len(RECORD_PREFIX):], record[1:1 + n], record[1 + n:])))
    return sorted(out, key=lambda pair: pair[0])  # stable: producers before their users at one step


def _future_facts(state: RunState, record: Fact) -> list[Fact]:
    s = state.task.streams[record[0][len(RECORD_PREFIX):]]
    return substitute(tuple(a for a in s.certified if a.pred.startswith(FUTURE_PREFIX)),
                      dict(zip(s.inputs + s.outputs, record[1:])))
