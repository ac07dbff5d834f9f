"""Which numeric facts of a task its actions can read."""

from __future__ import annotations

from typing import Callable

from llmtamp.pddl.model import Atom, Domain, FuncTerm, Increase, NumericFact, Problem
from llmtamp.pddl.walk import conjuncts, effect_leaves


def usable_cost_facts(domain: Domain, problem: Problem) -> Callable[[FuncTerm], bool]:
    """Which cost values of the task some ground action can read: a cost `(F ?a ?b)` of an action whose
    precondition holds a static atom `(P .. ?a .. ?b ..)` is read only for the (a, b) of P's atoms in the init;
    a cost under a `forall`, or of an action with no such atom, is always readable. A planner grounding actions
    (Fast Downward, fd_task) can leave the others out and find the same plans: on a roadmap (PDDLStream's motion)
    they are most of the task, a Distance per pair of confs against a Connected for few pairs."""
    changed = {leaf.atom.pred for a in domain.actions for leaf, _, _ in effect_leaves(a.effect)
               if not isinstance(leaf, Increase)}
    static = {p.name for p in domain.predicates} - changed - set(domain.derived_names)
    guards: dict[str, list[tuple[str, tuple[int, ...]]] | None] = {}  # function -> (P, positions); None: all
    for a in domain.actions:
        params = {p.name for p in a.params}
        pre = [c for c in conjuncts(a.precondition) if isinstance(c, Atom) and c.pred in static]
        for leaf, _, under in effect_leaves(a.effect):
            if not isinstance(leaf, Increase) or not isinstance(leaf.value, FuncTerm):
                continue
            name, args = leaf.value.name, leaf.value.args
            found = None
            if not under and all(x in params for x in args):
                found = next(((c.pred, tuple(c.args.index(x) for x in args)) for c in pre
                              if all(x in c.args for x in args)), None)
            known = guards.get(name, [])
            guards[name] = None if found is None or known is None else known + [found]
    keys: dict[str, set[tuple[str, ...]]] = {}
    wanted = {pred for g in guards.values() if g for pred, _ in g}
    by_pred: dict[str, list[Atom]] = {}
    for f in problem.init:
        if isinstance(f, Atom) and f.pred in wanted:
            by_pred.setdefault(f.pred, []).append(f)
    for name, g in guards.items():
        if g is not None:
            keys[name] = {tuple(atom.args[i] for i in pos) for pred, pos in g for atom in by_pred.get(pred, ())}
    return lambda term: term.name not in keys or term.args in keys[term.name]


def task_size(domain: Domain, problem: Problem) -> int:
    """The init facts of `problem` a planner grounding its actions reads: every atom, the readable costs."""
    usable = usable_cost_facts(domain, problem)
    return sum(1 for f in problem.init if not isinstance(f, NumericFact) or usable(f.term))
