"""A cheap delete-relaxed reachability test of a task's goal, weaker than Fast Downward's translator on purpose.

ADAPTIVE's first planner calls, at low complexity, are mostly tasks whose goal is unreachable even ignoring deletes
(an optimistic stream fact it needs is not there yet). Fast Downward's translator proves that after parsing,
normalising and exploring the task ("No relaxed solution"), ~10-40 ms a call on small tasks; this test proves the
common cases in about a millisecond, in-process, so the planner can skip the translator (and the search) for them.

It must never call a goal unreachable that Fast Downward's exploration reaches, or outcomes would change. So it
explores a relaxation of Fast Downward's relaxation: an action (or axiom) fires when the atoms its precondition
*must* contain are reachable, where a formula must contain the atoms of its `and`/`exists` skeleton only;
negations, disjunctions, implications, universal quantifiers, equality and the conditions of conditional effects
are taken as true, and a variable repeated within one atom need not repeat (Fast Downward's exploration does not
enforce that either: see required_atoms). Every atom Fast Downward's exploration reaches is then reached here too
(its rules require at least these atoms), so "unreachable" here implies "unreachable" there; the tests check it
against the translator on random ADL tasks. Types are facts as in Fast Downward (every
object has an atom for its type and each supertype), so a precondition on a type name is reachable as it is
there; a parameter no required atom binds ranges over every object, typed or not.

The test gives up (answers None, "unknown") past a work budget, so a large task costs little before it goes to
the translator as before.
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Iterator

from llmtamp.pddl.model import (
    AddEffect,
    And,
    AndEffect,
    Atom,
    Domain,
    Effect,
    Exists,
    ForallEffect,
    Formula,
    Problem,
    When,
    is_var,
)

DEFAULT_BUDGET = 200_000  # candidate bindings tried before giving up; ~0.1-0.3 s of Python at most

Pattern = tuple[str, tuple[str, ...]]  # (predicate, arguments: '?x' variables or object names)


class _OverBudget(Exception):
    pass


def required_atoms(f: Formula, fresh: Iterator[int]) -> list[Pattern]:
    """The atoms a state satisfying `f` must contain, read from its `and`/`exists` skeleton and relaxed as the
    module docstring says; an existential's variables are renamed apart (`fresh` numbers them), as they are new join
    variables. `=` is left out (a constraint this test may ignore)."""
    if isinstance(f, Atom):
        if f.pred == "=":
            return []
        # a variable repeated in one atom is a fresh variable at each further place: Fast Downward's exploration
        # turns (r ?a ?a) into (r ?a ?a@0) plus an equality, and then reaches (d o1) from (r o1 c1) through
        # `(:derived (d ?a) (r ?a ?a))`, so this test may not require the repeat either
        seen: set[str] = set()
        args = []
        for t in f.args:
            if is_var(t) and t in seen:
                t = f"{t}#{next(fresh)}"
            seen.add(t)
            args.append(t)
        return [(f.pred, tuple(args))]
    if isinstance(f, And):
        return [a for part in f.parts for a in required_atoms(part, fresh)]
    if isinstance(f, Exists):
        renamed = {p.name: f"{p.name}#{next(fresh)}" for p in f.params}
        return [(pred, tuple(renamed.get(t, t) for t in args)) for pred, args in required_atoms(f.body, fresh)]
    return []  # not, or, imply, forall: taken as true


def _added_atoms(effect: Effect, fresh: Iterator[int]) -> list[Pattern]:
    """Every atom `effect` may add, ignoring `when` conditions (taken as true); a `forall`'s variables are renamed
    apart (one may shadow an action parameter), so they stay free and range over every object."""
    if isinstance(effect, AddEffect):
        return [(effect.atom.pred, effect.atom.args)]
    if isinstance(effect, AndEffect):
        return [a for part in effect.parts for a in _added_atoms(part, fresh)]
    if isinstance(effect, When):
        return _added_atoms(effect.effect, fresh)
    if isinstance(effect, ForallEffect):
        renamed = {p.name: f"{p.name}#{next(fresh)}" for p in effect.params}
        return [(pred, tuple(renamed.get(t, t) for t in args)) for pred, args in _added_atoms(effect.effect, fresh)]
    return []  # deletes and cost increases


class _Rule:
    """body -> heads over variables; a head variable the body does not bind ranges over every object."""

    def __init__(self, body: list[Pattern], heads: list[Pattern]):
        body = list(dict.fromkeys(body))
        self.heads = heads
        self.full = body  # the join of the first round
        # later rounds: for each body position, the join that matches it against the last round's facts
        self.starts = [[atom] + body[:i] + body[i + 1:] for i, atom in enumerate(body)]


def _rules(domain: Domain, goal: list[Pattern]) -> list[_Rule]:
    """The actions' and axioms' rules that can matter to `goal`: those adding a predicate the goal needs, or a
    predicate the body of such a rule needs, and so on back (the others cannot change the answer)."""
    fresh = itertools.count()
    rules = []
    for action in domain.actions:
        heads = _added_atoms(action.effect, fresh)
        if heads:
            rules.append(_Rule(required_atoms(action.precondition, fresh), heads))
    for axiom in domain.axioms:
        head = (axiom.name, tuple(p.name for p in axiom.params))
        rules.append(_Rule(required_atoms(axiom.body, fresh), [head]))
    relevant = {pred for pred, _ in goal}
    kept: list[_Rule] = []
    while True:
        more = [r for r in rules if r not in kept and any(pred in relevant for pred, _ in r.heads)]
        if not more:
            return [r for r in rules if r in kept]  # in the domain's order
        kept.extend(more)
        relevant.update(pred for r in more for pred, _ in r.full)


def _type_facts(domain: Domain, problem: Problem) -> Iterator[Pattern]:
    supertypes: dict[str, list[str]] = {}
    for obj in tuple(domain.constants) + tuple(problem.objects):
        if obj.type not in supertypes:
            supertypes[obj.type] = domain.supertypes(obj.type)
        for t in supertypes[obj.type]:
            yield t, (obj.name,)


class _Facts:
    """The facts reached so far, indexed by (predicate, argument position, value) for the joins."""

    def __init__(self, objects: tuple[str, ...], budget: int):
        self.by_pred: dict[str, set[tuple[str, ...]]] = {}
        self.index: dict[tuple[str, int, str], list[tuple[str, ...]]] = {}
        self.objects = objects
        self.budget = budget

    def add(self, pred: str, fact: tuple[str, ...]) -> bool:
        known = self.by_pred.setdefault(pred, set())
        if fact in known:
            return False
        known.add(fact)
        for i, value in enumerate(fact):
            self.index.setdefault((pred, i, value), []).append(fact)
        return True

    def _candidates(self, pred: str, args: tuple[str, ...], binding: dict[str, str]) -> Collection[tuple[str, ...]]:
        """The facts of `pred` that agree with the atom on one bound argument (the fewest such)."""
        best: Collection[tuple[str, ...]] = self.by_pred.get(pred, ())
        for i, term in enumerate(args):
            value = binding.get(term, term if term[:1] != "?" else None)
            if value is not None:
                bucket = self.index.get((pred, i, value), ())
                if len(bucket) < len(best):
                    best = bucket
        return best

    def bindings(self, body: list[Pattern], binding: dict[str, str],
                 first: list[tuple[str, ...]] | None = None) -> Iterator[dict[str, str]]:
        """Every extension of `binding` under which all the body's atoms are facts, body[0] matched against
        `first` when given (the facts new in the last round), else the atom with the fewest candidate facts
        next; raises _OverBudget when the budget is spent."""
        if not body:
            yield binding
            return
        candidates: Collection[tuple[str, ...]]
        if first is not None:
            k, candidates = 0, first
        else:  # the atom with the fewest candidate facts next
            k, candidates = -1, ()
            for j, (pred, args) in enumerate(body):
                found = self._candidates(pred, args, binding)
                if k < 0 or len(found) < len(candidates):
                    k, candidates = j, found
                    if not found:
                        return
        args, rest = body[k][1], body[:k] + body[k + 1:]
        for fact in candidates:
            self.budget -= 1
            if self.budget < 0:
                raise _OverBudget
            if len(fact) != len(args):
                continue
            extended = dict(binding)
            for term, value in zip(args, fact):
                if term[:1] == "?":
                    if extended.setdefault(term, value) != value:
                        break
                elif term != value:
                    break
            else:
                yield from self.bindings(rest, extended)

    def ground(self, args: tuple[str, ...], binding: dict[str, str]) -> Iterator[tuple[str, ...]]:
        """`args` under `binding`, each variable it leaves free taken as every object."""
        free = sorted({t for t in args if is_var(t) and t not in binding})
        if not free:
            yield tuple(binding.get(t, t) for t in args)
            return
        self.budget -= len(self.objects) ** len(free)
        if self.budget < 0:
            raise _OverBudget
        for values in itertools.product(self.objects, repeat=len(free)):
            full = {**binding, **dict(zip(free, values))}
            yield tuple(full.get(t, t) for t in args)


def goal_relaxed_reachable(domain: Domain, problem: Problem, budget: int = DEFAULT_BUDGET) -> bool | None:
    """False when the goal is unreachable even ignoring deletes, negative conditions and the other parts of the
    relaxation in the module docstring (then Fast Downward's translator finds no relaxed solution either); True
    when that relaxation reaches it; None when `budget` candidate bindings did not settle it.

    Semi-naive: after the first round, a rule is joined only with a fact of the last round in one body position
    (each position in turn), so no binding is enumerated again in later rounds."""
    objects = tuple(dict.fromkeys(o.name for o in tuple(domain.constants) + tuple(problem.objects)))
    facts = _Facts(objects, budget)
    delta: dict[str, list[tuple[str, ...]]] = {}
    initial = [(f.pred, f.args) for f in problem.init if isinstance(f, Atom)] + list(_type_facts(domain, problem))
    for pred, args in initial:
        if facts.add(pred, args):
            delta.setdefault(pred, []).append(args)
    goal = required_atoms(problem.goal, itertools.count())
    rules = _rules(domain, goal)
    # a goal of ground atoms (the usual case) is settled the moment its last atom is found, mid-round
    missing = None if any(is_var(t) for _, args in goal for t in args) else set(goal)
    first_round = True
    try:
        while True:
            if missing is not None:
                missing -= {atom for atom in missing if atom[1] in facts.by_pred.get(atom[0], ())}
                if not missing:
                    return True
            elif next(facts.bindings(goal, {}), None) is not None:
                return True
            found: list[tuple[str, tuple[str, ...]]] = []
            for rule in rules:
                if first_round:
                    joins = [facts.bindings(rule.full, {})]
                else:
                    joins = [facts.bindings(order, {}, delta[order[0][0]]) for order in rule.starts
                             if order[0][0] in delta]
                for binding in itertools.chain.from_iterable(joins):
                    for pred, args in rule.heads:
                        for ground in facts.ground(args, binding):
                            found.append((pred, ground))
                            if missing is not None and (pred, ground) in missing:
                                missing.discard((pred, ground))
                                if not missing:
                                    return True
            delta = {}
            for pred, args in found:
                if facts.add(pred, args):
                    delta.setdefault(pred, []).append(args)
            if not delta:
                return False
            first_round = False
    except _OverBudget:
        return None


__all__ = ["goal_relaxed_reachable", "required_atoms"]
