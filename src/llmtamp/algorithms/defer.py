"""Deferred stream evaluation: results a plan needs only after a replanning action stay unevaluated (PDDLStream's
`replan_actions` with `StreamInfo(defer_fn=...)`, scheduling/plan_streams.py `recover_stream_plan`).

The replan step is one past the plan's first action named in `replan_actions` (one past the plan when there is
none, so nothing waits). Each result of the stream plan gets the index of the first action that needs it: of the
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

import math
from collections.abc import Collection

from llmtamp.algorithms.instances import substitute
from llmtamp.algorithms.run_state import RunState
from llmtamp.algorithms.stream_plan import Step, StreamPlan
from llmtamp.errors import ConfigError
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
    if not replan_actions or not sp.steps:
        return
    n = len(sp.action_plan)
    replan_step = min([i + 1 for i, (name, _) in enumerate(sp.action_plan) if name in replan_actions] or [n + 1])
    if replan_step > n:
        return
    steps = sp.steps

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
        certified = substitute(s.stream.certified, dict(zip(s.stream.inputs + s.stream.outputs, s.inputs + s.outputs)))
        at = min((needed_at.get(f, math.inf) for f in certified), default=math.inf)
        latest[i] = int(at) if math.isfinite(at) and deferrable(s) else 0
        for d in substitute(s.stream.domain, dict(zip(s.stream.inputs, s.inputs))):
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
