"""BILEVEL's learned constraints: "the objects that made this action's streams fail must be moved first".

Built on the model, not on text, and for any domain: a culprit is a real input of the failed stream that takes
part in it with its initial value (an initial fluent fact lies within the stream's inputs) and is not an
argument of the failed action. The failed action gains the
precondition "no culprit still blocks my offended argument"; every action that deletes a fluent fact about
an object clears that object's blocks. Samples and caches are kept across the re-plan.
"""

from __future__ import annotations

import dataclasses

from llmtamp.algorithms.run_state import RunState
from llmtamp.algorithms.stream_plan import StreamPlan
from llmtamp.pddl.model import (
    AndEffect,
    And,
    Atom,
    DelEffect,
    Exists,
    ForallEffect,
    Not,
    Param,
    PredicateDef,
)
from llmtamp.pddl.walk import effect_nodes

BLOCKS_PREFIX = "blocks--"


def add_failure_constraint(state: RunState, plan: StreamPlan, failed_index: int, mapping: dict[str, str]) -> bool:
    """Add the constraint for the failed step; returns False when there is no culprit (nothing added)."""
    step = plan.steps[failed_index]
    free = [a for a in step.inputs + step.outputs if state.table.is_optimistic(a)]
    uses = sorted({plan.first_use[a] for a in free if a in plan.first_use})
    if not uses:
        return False
    action_name, opt_args = plan.action_plan[uses[0]]
    args = tuple(mapping.get(a, a) for a in opt_args)
    inputs = tuple(mapping.get(a, a) for a in step.inputs)
    # a culprit takes part in the failure *with its initial value*: some initial fluent fact lies entirely
    # within the failed step's inputs (e.g. AtPose(red, p_red) for a collision test against red at p_red)
    present = set(inputs)
    initial = [f for f in state.task.init_facts if f[0] in state.facts.fluent_preds and set(f[1:]) <= present]
    movable = {a for f in initial for a in f[1:]}
    culprits = [c for c in inputs if state.facts.is_real(c) and c in movable and c not in args]
    action = state.facts.domain.action(action_name)
    if action is None:  # unreachable: extract_stream_plan rejects a plan with an unknown action
        raise ValueError(f"plan action {action_name!r} is not in the domain")
    offended = [(p, a) for p, a in zip(action.params, args) if a in inputs and state.facts.is_real(a) and a not in culprits]
    if not culprits or not offended:
        return False
    param, target = offended[0]
    pred = BLOCKS_PREFIX + action.name
    new_facts = {(pred, c, target) for c in culprits} - state.facts.constraint_facts
    if not new_facts:
        return False
    domain = state.facts.domain
    if domain.predicate(pred) is None:
        guard = Not(Exists((Param("?blocker"),), Atom(pred, ("?blocker", param.name))))
        actions = []
        for a in domain.actions:
            pre = And((a.precondition, guard)) if a.name == action.name else a.precondition
            clears = []
            deleted = [e.atom for e in effect_nodes(a.effect) if isinstance(e, DelEffect)]
            fluent_params = {t for d in deleted for t in d.args if t.startswith("?")}
            for v in sorted(fluent_params):
                clears.append(ForallEffect((Param("?blocked"),), DelEffect(Atom(pred, (v, "?blocked")))))
            eff = AndEffect((a.effect,) + tuple(clears)) if clears else a.effect
            actions.append(dataclasses.replace(a, precondition=pre, effect=eff))
        preds = domain.predicates + (PredicateDef(pred, (Param("?culprit"), Param("?offended"))),)
        state.facts.set_domain(dataclasses.replace(domain, actions=tuple(actions), predicates=preds))
    state.facts.constraint_facts |= new_facts
    state.events.emit("constraint", action=action.name, culprits=culprits, offended=target)
    return True
