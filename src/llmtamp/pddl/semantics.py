"""Ground semantics of the PDDL model: formulas in states, derived predicates, effects, and explanations.

A state is a set of ground atoms written as tuples ``(pred, arg1, ...)``; derived atoms are computed from it by a
stratified fixpoint. `explain` returns the base literals that make a formula true (or false), which the validator
uses to name unsatisfied literals and the engine uses to find the stream facts and tests a plan relies on.
"""

from __future__ import annotations

import itertools
import math
from collections import defaultdict
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

from llmtamp.errors import ValidationError
from llmtamp.pddl.model import (
    Action,
    AddEffect,
    And,
    Atom,
    Axiom,
    DelEffect,
    Domain,
    Effect,
    Exists,
    Forall,
    Formula,
    FuncTerm,
    Imply,
    Not,
    Or,
    Param,
    is_var,
)
from llmtamp.pddl.walk import effect_leaves, formula_nodes

GroundAtom = tuple  # (pred, arg, ...)
Binding = dict[str, str]
Literal = tuple[GroundAtom, bool]  # (atom, required truth)


class Universe:
    """Objects with their types, for quantifiers over typed variables."""

    def __init__(self, domain: Domain, objects: Iterable[Param]):
        self.by_type: dict[str, list[str]] = defaultdict(list)
        seen: set[str] = set()
        for obj in list(domain.constants) + list(objects):
            if obj.name in seen:
                continue
            seen.add(obj.name)
            for t in domain.supertypes(obj.type):
                self.by_type[t].append(obj.name)
        self.type_of = {o.name: o.type for o in list(domain.constants) + list(objects)}
        self._members = {t: frozenset(objs) for t, objs in self.by_type.items()}

    def of(self, type_name: str) -> list[str]:
        return self.by_type.get(type_name, [])

    def is_a(self, obj: str, type_name: str) -> bool:
        """Whether `obj` belongs to `type_name` (untyped variables range over every object)."""
        return type_name == "object" or obj in self._members.get(type_name, ())


class StateIndex:
    """Atoms of one state grouped by predicate, with lazily built per-argument indexes for joins.

    An optional read-only `parent` holds atoms shared by many states (e.g. the static facts of a task), so a
    per-state index only stores what differs.
    """

    def __init__(self, atoms: Iterable[GroundAtom], parent: "StateIndex | None" = None):
        self.parent = parent
        self.atoms: set[GroundAtom] = set()
        self.by_pred: dict[str, list[tuple]] = defaultdict(list)
        self._pos: dict[tuple[str, int], dict[str, list[tuple]]] = {}
        for a in atoms:
            if parent is None or a not in parent:
                if a not in self.atoms:
                    self.atoms.add(a)
                    self.by_pred[a[0]].append(a[1:])

    def add(self, atom: GroundAtom) -> bool:
        if atom in self:
            return False
        self.atoms.add(atom)
        self.by_pred[atom[0]].append(atom[1:])
        for (pred, i), idx in self._pos.items():
            if pred == atom[0]:
                idx[atom[1 + i]].append(atom[1:])
        return True

    def __contains__(self, atom: GroundAtom) -> bool:
        return atom in self.atoms or (self.parent is not None and atom in self.parent)

    def all_atoms(self) -> set[GroundAtom]:
        return self.atoms | (self.parent.all_atoms() if self.parent is not None else set())

    def count(self, pred: str) -> int:
        return len(self.by_pred.get(pred, ())) + (self.parent.count(pred) if self.parent is not None else 0)

    def matches(self, pred: str, pattern: tuple[str | None, ...]) -> list[tuple]:
        """Argument tuples of `pred` agreeing with the bound (non-None) positions of `pattern`."""
        own = self._own_matches(pred, pattern)
        if self.parent is None:
            return own
        return self.parent.matches(pred, pattern) + own

    def _own_matches(self, pred: str, pattern: tuple[str | None, ...]) -> list[tuple]:
        if pred not in self.by_pred:
            return []
        best = None
        for i, v in enumerate(pattern):
            if v is not None:
                key = (pred, i)
                idx = self._pos.get(key)
                if idx is None:
                    idx = defaultdict(list)
                    for args in self.by_pred.get(pred, ()):
                        idx[args[i]].append(args)
                    self._pos[key] = idx
                cand = idx.get(v, [])
                if best is None or len(cand) < len(best):
                    best = cand
        cands = self.by_pred.get(pred, []) if best is None else best
        return [c for c in cands if all(p is None or p == c[i] for i, p in enumerate(pattern))]


def ground(atom: Atom, b: Binding) -> GroundAtom:
    return (atom.pred,) + tuple(b.get(t, t) if is_var(t) else t for t in atom.args)


def substitute(f: Formula, binding: dict[str, str]) -> Formula:
    """`f` with free variables replaced by `binding` (quantified names shadow the binding)."""
    if isinstance(f, Atom):
        return Atom(f.pred, tuple(binding.get(t, t) for t in f.args))
    if isinstance(f, Not):
        return Not(substitute(f.arg, binding))
    if isinstance(f, (And, Or)):
        return type(f)(tuple(substitute(p, binding) for p in f.parts))
    if isinstance(f, Imply):
        return Imply(substitute(f.cond, binding), substitute(f.then, binding))
    if isinstance(f, (Exists, Forall)):
        inner = {k: v for k, v in binding.items() if k not in {p.name for p in f.params}}
        return type(f)(f.params, substitute(f.body, inner))
    raise TypeError(f)


def free_vars(f: Formula) -> set[str]:
    if isinstance(f, Atom):
        return {t for t in f.args if is_var(t)}
    if isinstance(f, Not):
        return free_vars(f.arg)
    if isinstance(f, (And, Or)):
        return set().union(*(free_vars(p) for p in f.parts)) if f.parts else set()
    if isinstance(f, Imply):
        return free_vars(f.cond) | free_vars(f.then)
    if isinstance(f, (Exists, Forall)):
        return free_vars(f.body) - {p.name for p in f.params}
    raise TypeError(f)


class Evaluator:
    """Evaluates formulas over one state (base atoms + derived atoms computed on construction)."""

    def __init__(
        self,
        domain: Domain,
        universe: Universe,
        base: Iterable[GroundAtom],
        shared: StateIndex | None = None,
        blocked_predicates: frozenset[str] = frozenset(),
        leaf_predicates: frozenset[str] = frozenset(),
    ):
        self.domain = domain
        self.leaf_predicates = leaf_predicates  # derived predicates that `explain` reports as literals
        self.universe = universe
        self.derived = domain.derived_names
        self.blocked_predicates = blocked_predicates
        self.index = StateIndex(base, parent=shared)
        self.why: dict[GroundAtom, Binding] = {}  # derived atom -> binding of its axiom that proved it
        # suffixes for quantified variables joined in place: a space never occurs in a parsed name
        self._fresh = itertools.count()
        self._axioms_by_head = defaultdict(list)
        for ax in domain.axioms:
            self._axioms_by_head[ax.name].append(ax)
        # Derived atoms are computed on demand: a ground query is answered top-down (memoised), and a
        # predicate is materialised bottom-up only when a join needs all of its atoms. Recursive predicates
        # are always materialised together, by a stratified fixpoint.
        self._recursive = recursive_predicates(domain)
        self._materialized: set[str] = set()
        self._memo: dict[GroundAtom, bool] = {}

    # ---- derived predicates -----------------------------------------------------------------------------
    def _derived_holds(self, g: GroundAtom) -> bool:
        pred = g[0]
        if pred in self._materialized:
            return g in self.index
        if pred in self._recursive:
            self._materialize(pred)
            return g in self.index
        known = self._memo.get(g)
        if known is not None:
            return known
        self._memo[g] = False
        for ax in self._axioms_by_head[pred]:
            if not all(self.universe.is_a(v, p.type) for p, v in zip(ax.params, g[1:])):
                continue  # a typed head only derives atoms over objects of its types
            hb = dict(zip([p.name for p in ax.params], g[1:]))
            for nb in self.solutions(ax.body, hb, needed=[], params=ax.params):
                self.why[g] = nb
                self._memo[g] = True
                return True
        return False

    def _materialize(self, pred: str) -> None:
        if pred in self._materialized:
            return
        group = [pred] if pred not in self._recursive else sorted(self._recursive)
        self._materialized.update(group)
        axioms = [ax for name in group for ax in self._axioms_by_head[name]]
        for stratum in stratify(self.domain):
            todo = [ax for ax in stratum if ax in axioms]
            changed = bool(todo)
            while changed:
                changed = False
                for ax in todo:
                    head_vars = [p.name for p in ax.params]
                    for b in list(self.solutions(ax.body, {}, needed=head_vars, params=ax.params)):
                        atom = (ax.name,) + tuple(b[v] for v in head_vars)
                        if self.index.add(atom):
                            self.why[atom] = b
                            changed = True

    # ---- truth ----------------------------------------------------------------------------------------------
    def holds(self, f: Formula, b: Binding | None = None) -> bool:
        b = b or {}
        if isinstance(f, Atom):
            g = ground(f, b)
            if f.pred == "=":
                return g[1] == g[2]
            if f.pred in self.derived:
                return self._derived_holds(g)
            return g in self.index
        if isinstance(f, Not):
            return not self.holds(f.arg, b)
        if isinstance(f, And):
            return all(self.holds(p, b) for p in f.parts)
        if isinstance(f, Or):
            return any(self.holds(p, b) for p in f.parts)
        if isinstance(f, Imply):
            return (not self.holds(f.cond, b)) or self.holds(f.then, b)
        if isinstance(f, Exists):
            return next(iter(self.solutions(f.body, b, needed=[p.name for p in f.params], params=f.params)), None) is not None
        if isinstance(f, Forall):
            if isinstance(f.body, Imply) and not any(q.name in b for q in f.params):
                # forall x (C -> T) is "no x with C and not T": joining C's atoms first visits only the x that
                # satisfy C, not every tuple of objects (place's collision check over all (?b2 ?p2) pairs)
                counter = And((f.body.cond, Not(f.body.then)))
                names = [q.name for q in f.params]
                return next(iter(self.solutions(counter, b, needed=names, params=f.params)), None) is None
            return all(self.holds(f.body, nb) for nb in self._enumerate(f.params, b))
        raise TypeError(f)

    def _enumerate(self, params: tuple[Param, ...], b: Binding) -> Iterator[Binding]:
        if not params:
            yield b
            return
        first, rest = params[0], params[1:]
        for obj in self.universe.of(first.type):
            nb = dict(b)
            nb[first.name] = obj
            yield from self._enumerate(rest, nb)

    def solutions(self, f: Formula, b: Binding, needed: list[str], params: tuple[Param, ...] = ()) -> Iterator[Binding]:
        """Bindings extending `b` (over at least `needed`) under which `f` holds; joins positive atoms first."""
        parts: list[Formula] = list(f.parts) if isinstance(f, And) else [f]
        types = {p.name: p.type for p in params}
        yield from self._join(parts, b, set(needed), types)

    def _join(self, parts: list[Formula], b: Binding, needed: set[str], types: dict[str, str]) -> Iterator[Binding]:
        if not parts:
            missing = [v for v in needed if v not in b]
            if not missing:
                yield b
                return
            for nb in self._enumerate(tuple(Param(v, types.get(v, "object")) for v in missing), b):
                yield nb
            return
        # pick the most constrained positive base/derived atom; otherwise a part whose vars are all bound
        pick, best = None, None
        for i, p in enumerate(parts):
            if isinstance(p, Atom) and p.pred != "=":
                n_unbound = sum(1 for t in p.args if is_var(t) and t not in b)
                lazy = n_unbound and p.pred in self.derived and p.pred not in self._materialized
                score = (n_unbound, math.inf if lazy else self.index.count(p.pred))
                if best is None or score < best:
                    pick, best = i, score
        if pick is None:
            for i, p in enumerate(parts):
                if not (free_vars(p) - set(b)):
                    pick = i
                    break
        if pick is None:
            for i, p in enumerate(parts):
                if isinstance(p, (Or, Exists, And)):
                    pick = i
                    break
        if pick is None:
            # a nested formula with unbound variables and nothing to join on: bind them by enumeration
            p = parts[0]
            loose = sorted(free_vars(p) - set(b))
            for nb in self._enumerate(tuple(Param(v, types.get(v, "object")) for v in loose), b):
                if self.holds(p, nb):
                    yield from self._join(parts[1:], nb, needed, types)
            return
        p, rest = parts[pick], parts[:pick] + parts[pick + 1 :]
        unbound = free_vars(p) - set(b)
        if not unbound:
            if self.holds(p, b):
                yield from self._join(rest, b, needed, types)
            return
        if isinstance(p, Atom):
            if p.pred in self.derived:
                self._materialize(p.pred)
            pattern = tuple(None if (is_var(t) and t not in b) else b.get(t, t) for t in p.args)
            for args in self.index.matches(p.pred, pattern):
                nb = dict(b)
                ok = True
                for t, v in zip(p.args, args):
                    if is_var(t) and t not in nb and not self.universe.is_a(v, types.get(t, "object")):
                        ok = False
                        break
                    if is_var(t) and nb.setdefault(t, v) != v:
                        ok = False
                        break
                if ok:
                    yield from self._join(rest, nb, needed, types)
            return
        if isinstance(p, And):
            yield from self._join(list(p.parts) + rest, b, needed, types)
            return
        if isinstance(p, Or):
            seen: list[Binding] = []
            for q in p.parts:
                for nb in self._join([q] + rest, b, needed, types):
                    if nb not in seen:
                        seen.append(nb)
                        yield nb
            return
        # Exists whose free variables are not bound yet: join its body in place, under fresh names so that
        # sibling quantifiers over the same variable name stay independent (only an Exists gets here: other parts
        # are picked only once their variables are bound)
        if not isinstance(p, Exists):
            raise TypeError(p)
        params, body = self._rename_apart(p)
        inner_types = dict(types, **{q.name: q.type for q in params})
        yield from self._join([body] + rest, b, needed, inner_types)

    def _rename_apart(self, f: Exists) -> tuple[tuple[Param, ...], Formula]:
        k = next(self._fresh)
        names = {q.name: f"{q.name} {k}" for q in f.params}
        return tuple(Param(names[q.name], q.type) for q in f.params), substitute(f.body, names)

    # ---- explanations ---------------------------------------------------------------------------------------
    def explain(self, f: Formula, b: Binding | None = None, truth: bool = True) -> list[Literal]:
        """Base literals (atom, truth) that make `f` evaluate to `truth` here (which it must)."""
        out: list[Literal] = []
        self._explain(f, b or {}, truth, out, set())
        return out

    def _explain(self, f: Formula, b: Binding, truth: bool, out: list, seen: set) -> None:
        if isinstance(f, Atom):
            g = ground(f, b)
            if f.pred == "=":
                return
            if f.pred in self.derived and f.pred not in self.leaf_predicates:
                self._derived_holds(g)  # make sure its proof (self.why) is known
                key = (g, truth)
                if key in seen:
                    return
                seen.add(key)
                for ax in self._axioms_by_head[f.pred]:
                    hb = dict(zip([p.name for p in ax.params], g[1:]))
                    if truth:
                        if g in self.why and self._axiom_matches(ax, g):
                            self._explain(ax.body, self.why[g], True, out, seen)
                            return
                    else:
                        self._explain_false_body(ax.body, hb, out, seen)
                if truth and g not in self.why:
                    raise ValidationError(f"cannot explain derived atom {g}")
                return
            out.append((g, truth))
            return
        if isinstance(f, Not):
            self._explain(f.arg, b, not truth, out, seen)
            return
        if isinstance(f, Imply):
            self._explain(Or((Not(f.cond), f.then)), b, truth, out, seen)
            return
        if isinstance(f, (And, Or)):
            conj = isinstance(f, And) == truth  # need all parts at `truth`
            if conj:
                for p in f.parts:
                    self._explain(p, b, truth, out, seen)
            else:
                for p in f.parts:
                    if self.holds(p, b) == truth:
                        self._explain(p, b, truth, out, seen)
                        return
            return
        if isinstance(f, Exists) and truth or isinstance(f, Forall) and not truth:
            body = f.body if truth else Not(f.body)
            for nb in self.solutions(body, b, needed=[p.name for p in f.params], params=f.params):
                self._explain(body, nb, True, out, seen)
                return
            return
        # Exists false / Forall true: every instance needs explaining
        if isinstance(f, Forall) and self._base_guard(f, b):
            self._explain_guarded_forall(f, b, out, seen)
            return
        body = f.body if isinstance(f, Forall) else Not(f.body)
        self._explain_false_body(Not(body), b, out, seen, params=f.params)

    def _base_guard(self, f: Forall, b: Binding) -> bool:
        """Whether `f` is `forall X (C -> T)` with C a conjunction of base atoms (no derived, blocked or `=`
        atom) over X and bound variables, X shadowing nothing in `b`."""
        if not isinstance(f.body, Imply) or any(q.name in b for q in f.params):
            return False
        cond = f.body.cond
        parts = cond.parts if isinstance(cond, And) else (cond,)
        if not all(isinstance(p, Atom) and p.pred != "=" and p.pred not in self.derived
                   and p.pred not in self.blocked_predicates for p in parts):
            return False
        return free_vars(cond) <= {q.name for q in f.params} | set(b)

    def _explain_guarded_forall(self, f: Forall, b: Binding, out: list, seen: set) -> None:
        """`forall X (C -> T)` true with a base-atom guard C: explain T for the X that satisfy C (joined on C's
        atoms), in the order enumerating every X would reach them. The other X make C false, which only names
        absent base atoms (nothing a stream certifies), so they are not listed; enumerating them was quadratic
        in the objects (place's collision check over every (?b2 ?p2) pair)."""
        assert isinstance(f.body, Imply)
        names = [q.name for q in f.params]
        position = [{o: i for i, o in enumerate(self.universe.of(q.type))} for q in f.params]
        keyed: dict[tuple, Binding] = {}
        for nb in self.solutions(f.body.cond, b, needed=names, params=f.params):
            key = tuple(pos.get(nb[n]) for pos, n in zip(position, names))
            if None not in key:  # an object outside the universe is never enumerated
                keyed.setdefault(key, nb)
        for key in sorted(keyed):
            self._explain(f.body.then, keyed[key], True, out, seen)

    def _axiom_matches(self, ax: Axiom, g: GroundAtom) -> bool:
        b = self.why[g]
        return all(b.get(p.name) == v for p, v in zip(ax.params, g[1:]))

    def _flatten_conjunction(self, f: Formula, parts: list, params: list) -> None:
        """Collect conjuncts, dropping double negations and pulling existentials (renamed apart) up."""
        while isinstance(f, Not) and isinstance(f.arg, Not):
            f = f.arg.arg
        if isinstance(f, And):
            for q in f.parts:
                self._flatten_conjunction(q, parts, params)
        elif isinstance(f, Exists):
            ps, body = self._rename_apart(f)
            params.extend(ps)
            self._flatten_conjunction(body, parts, params)
        else:
            parts.append(f)

    def _explain_false_body(self, body: Formula, b: Binding, out: list, seen: set, params: tuple[Param, ...] = ()) -> None:
        """Explain that `body` is false for every extension of `b` over its free variables (and `params`)."""
        flat: list[Formula] = []
        extra: list[Param] = list(params)
        self._flatten_conjunction(body, flat, extra)
        types = {p.name: p.type for p in extra}
        # a binding must make the "anchor" positive atoms true before any other part can be blamed
        anchors: list[Formula] = [p for p in flat if isinstance(p, Atom) and p.pred != "=" and not self._is_blocked_pred(p.pred)]
        others = sorted((p for p in flat if p not in anchors), key=self._mentions_blocked)
        anchor_vars = set().union(*(free_vars(a) for a in anchors)) if anchors else set()
        for nb in self._join(anchors, b, anchor_vars - set(b), types):
            for p in others:
                unbound = sorted(free_vars(p) - set(nb))
                if not unbound:
                    if not self.holds(p, nb):
                        self._explain(p, nb, False, out, seen)
                        break
                    continue
                # p has variables no anchor binds: it is false for every value of them
                scoped = tuple(Param(v, types.get(v, "object")) for v in unbound)
                if all(not self.holds(p, eb) for eb in self._enumerate(scoped, nb)):
                    for eb in self._enumerate(scoped, nb):
                        self._explain(p, eb, False, out, seen)
                    break

    def _is_blocked_pred(self, pred: str) -> bool:
        return pred in self.blocked_predicates

    def _mentions_blocked(self, f: Formula) -> bool:
        return any(isinstance(n, Atom) and n.pred in self.blocked_predicates for n, _ in formula_nodes(f))


def recursive_predicates(domain: Domain) -> frozenset[str]:
    """Derived predicates that depend on themselves, directly or through other derived predicates."""
    derived = domain.derived_names
    deps: dict[str, set[str]] = defaultdict(set)
    for ax in domain.axioms:
        deps[ax.name].update(n.pred for n, _ in formula_nodes(ax.body) if isinstance(n, Atom) and n.pred in derived)
    out = set()
    for start in derived:
        seen, stack = set(), list(deps[start])
        while stack:
            d = stack.pop()
            if d == start:
                out.add(start)
                break
            if d not in seen:
                seen.add(d)
                stack.extend(deps[d])
    return frozenset(out)


def stratify(domain: Domain) -> list[list[Axiom]]:
    """Group axioms into strata so a predicate used negatively is complete before it is read."""
    derived = domain.derived_names
    if not derived:
        return []
    level = {d: 0 for d in derived}

    def deps(f: Formula, neg: bool, acc: list[tuple[str, bool]]) -> None:
        if isinstance(f, Atom):
            if f.pred in derived:
                acc.append((f.pred, neg))
        elif isinstance(f, Not):
            deps(f.arg, not neg, acc)
        elif isinstance(f, (And, Or)):
            for p in f.parts:
                deps(p, neg, acc)
        elif isinstance(f, Imply):
            deps(f.cond, not neg, acc)
            deps(f.then, neg, acc)
        elif isinstance(f, Exists):
            deps(f.body, neg, acc)
        elif isinstance(f, Forall):  # forall = not exists not: its body is read negatively twice
            deps(f.body, neg, acc)
            deps(f.body, not neg, acc)

    edges = []
    for ax in domain.axioms:
        acc: list[tuple[str, bool]] = []
        deps(ax.body, False, acc)
        edges += [(ax.name, d, neg) for d, neg in acc]
    n = len(derived)
    for _ in range(n + 1):
        changed = False
        for head, dep, neg in edges:
            need = level[dep] + (1 if neg else 0)
            if level[head] < need:
                level[head] = need
                changed = True
        if not changed:
            break
    else:
        raise ValidationError("derived predicates are not stratifiable (negation through recursion)")
    if any(v > n for v in level.values()):
        raise ValidationError("derived predicates are not stratifiable (negation through recursion)")
    strata: dict[int, list[Axiom]] = defaultdict(list)
    for ax in domain.axioms:
        strata[level[ax.name]].append(ax)
    return [strata[k] for k in sorted(strata)]


@dataclass
class StepEffects:
    adds: set[GroundAtom]
    dels: set[GroundAtom]
    cost_terms: list[float | tuple]  # numbers, or ground function terms (name, args...)


def collect_effects(ev: Evaluator, eff: Effect, b: Binding, out: StepEffects) -> None:
    """Ground effects of an action under binding `b`, with conditions evaluated in the pre-state `ev`."""
    for leaf, conditions, params in effect_leaves(eff):
        for nb in ev._enumerate(params, b):
            if all(ev.holds(c, nb) for c in conditions):
                if isinstance(leaf, AddEffect):
                    out.adds.add(ground(leaf.atom, nb))
                elif isinstance(leaf, DelEffect):
                    out.dels.add(ground(leaf.atom, nb))
                else:
                    v = leaf.value
                    out.cost_terms.append((v.name,) + tuple(nb.get(t, t) for t in v.args) if isinstance(v, FuncTerm)
                                          else float(v))


def apply_action(ev: Evaluator, action: Action, args: tuple[str, ...], base: set[GroundAtom]) -> tuple[set[GroundAtom], StepEffects]:
    """Successor base state (deletes before adds, as in PDDL) and the step's effects."""
    b = dict(zip([p.name for p in action.params], args))
    eff = StepEffects(set(), set(), [])
    collect_effects(ev, action.effect, b, eff)
    return (base - eff.dels) | eff.adds, eff
