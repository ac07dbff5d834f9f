"""Compile negated tests into the domain: a failed test becomes a fact that switches on the axioms using it.

A test (no outputs) whose certified predicates occur only negated in the domain (typically `(not (CFree...))`
inside an `Unsafe...` axiom) is *negated*: optimistically it passes, so the planner never needs to ask for it,
and when a real evaluation fails, the fact `(failed--TEST inputs)` is added. A literal `(not (P args))` becomes
`(and (failed--TEST args') domain(args'))` and `(P args)` becomes `(and (not (failed--TEST args')) domain(args'))`.
"""

from __future__ import annotations

import dataclasses

from llmtamp.errors import ValidationError
from llmtamp.pddl.model import (
    And,
    Atom,
    Domain,
    Exists,
    Forall,
    Formula,
    Imply,
    Not,
    Or,
    Param,
    PredicateDef,
    When,
    Effect,
)
from llmtamp.pddl.walk import effect_nodes, map_effect
from llmtamp.streams.definitions import StreamDef

FAILED_PREFIX = "failed--"


def failed_predicate(stream: StreamDef) -> str:
    return FAILED_PREFIX + stream.name


def _polarities(f: Formula, neg: bool, acc: dict[str, set[bool]]) -> None:
    if isinstance(f, Atom):
        acc.setdefault(f.pred, set()).add(neg)
    elif isinstance(f, Not):
        _polarities(f.arg, not neg, acc)
    elif isinstance(f, (And, Or)):
        for p in f.parts:
            _polarities(p, neg, acc)
    elif isinstance(f, Imply):
        _polarities(f.cond, not neg, acc)
        _polarities(f.then, neg, acc)
    elif isinstance(f, (Exists, Forall)):
        _polarities(f.body, neg, acc)


def domain_formulas(domain: Domain) -> list[Formula]:
    out: list[Formula] = [a.precondition for a in domain.actions] + [ax.body for ax in domain.axioms]
    for a in domain.actions:
        out.extend(e.cond for e in effect_nodes(a.effect) if isinstance(e, When))
    return out


def find_negated_tests(domain: Domain, streams: list[StreamDef], goal: Formula) -> list[StreamDef]:
    """Tests compiled as negated: those only used negated, and fluent tests (used either way, decided per state)."""
    pol: dict[str, set[bool]] = {}
    for f in domain_formulas(domain) + [goal]:
        _polarities(f, False, pol)
    in_stream_domains = {a.pred for s in streams for a in s.domain}
    certifiers: dict[str, int] = {}
    for s in streams:
        for a in s.certified:
            certifiers[a.pred] = certifiers.get(a.pred, 0) + 1
    out = []
    for s in streams:
        if s.kind not in ("test", "predicate"):
            continue
        preds = {a.pred for a in s.certified}
        if any(p in in_stream_domains or certifiers[p] > 1 for p in preds):
            continue
        if not s.fluents and not all(pol.get(p) == {True} for p in preds):
            continue
        # every input must be recoverable from each certified atom's arguments
        if not all(set(s.inputs) <= set(a.args) for a in s.certified):
            continue
        out.append(s)
    return out


class NegationCompiler:
    def __init__(self, negated: list[StreamDef]):
        self.by_pred: dict[str, StreamDef] = {}
        for s in negated:
            for a in s.certified:
                self.by_pred[a.pred] = s
        self.templates = {a.pred: a for s in negated for a in s.certified}

    def _replacement(self, atom: Atom, positive: bool) -> Formula:
        s = self.by_pred[atom.pred]
        template = self.templates[atom.pred]
        mapping = dict(zip(template.args, atom.args))
        failed = Atom(failed_predicate(s), tuple(mapping[v] for v in s.inputs))
        dom = tuple(Atom(d.pred, tuple(mapping.get(t, t) for t in d.args)) for d in s.domain)
        return And(((Not(failed) if positive else failed),) + dom)

    def formula(self, f: Formula) -> Formula:
        if isinstance(f, Atom):
            return self._replacement(f, True) if f.pred in self.by_pred else f
        if isinstance(f, Not):
            if isinstance(f.arg, Atom) and f.arg.pred in self.by_pred:
                return self._replacement(f.arg, False)
            return Not(self.formula(f.arg))
        if isinstance(f, (And, Or)):
            return type(f)(tuple(self.formula(p) for p in f.parts))
        if isinstance(f, Imply):
            return Imply(self.formula(f.cond), self.formula(f.then))
        if isinstance(f, (Exists, Forall)):
            return type(f)(f.params, self.formula(f.body))
        raise TypeError(f)

    def effect(self, e: Effect) -> Effect:
        return map_effect(e, condition=self.formula)


def compile_negated(domain: Domain, negated: list[StreamDef]) -> Domain:
    if not negated:
        return domain
    return _with_failed_predicates(domain, NegationCompiler(negated), negated, "the failed test", axioms=True)


def _with_failed_predicates(domain: Domain, comp: NegationCompiler, streams: list[StreamDef], role: str,
                            axioms: bool) -> Domain:
    """`domain` with its action conditions (and, with `axioms`, axiom bodies) rewritten by `comp` and a
    `failed--S(inputs)` predicate declared for every stream; a name the domain already uses is an error."""
    actions = tuple(
        dataclasses.replace(a, precondition=comp.formula(a.precondition), effect=comp.effect(a.effect))
        for a in domain.actions
    )
    bodies = tuple(dataclasses.replace(ax, body=comp.formula(ax.body)) for ax in domain.axioms) if axioms else domain.axioms
    existing = {p.name for p in domain.predicates}
    preds = list(domain.predicates)
    for s in streams:
        name = failed_predicate(s)
        if name in existing:
            raise ValidationError(f"predicate name {name!r} is reserved for {role} {s.name!r}")
        preds.append(PredicateDef(name, tuple(Param(v) for v in s.inputs)))
    return dataclasses.replace(domain, actions=actions, axioms=bodies, predicates=tuple(preds))


class _FluentBlocks(NegationCompiler):
    """A positive use of a fluent stream's certified fact keeps the fact and adds `(not (failed--S inputs))`."""

    def _replacement(self, atom: Atom, positive: bool) -> Formula:
        if not positive:
            return Not(atom)
        s = self.by_pred[atom.pred]
        mapping = dict(zip(self.templates[atom.pred].args, atom.args))
        return And((atom, Not(Atom(failed_predicate(s), tuple(mapping[v] for v in s.inputs)))))


def compile_fluent_blocks(domain: Domain, streams: list[StreamDef]) -> Domain:
    """Streams with :fluents and outputs fail per state, as fluent tests do: every action condition using one's
    certified fact also asks that `failed--S(inputs)` not hold, and the axioms that a failed call adds
    (facts.py, _block_in_state) derive it in the states where the stream failed (PDDLStream's blocked facts)."""
    if not streams:
        return domain
    return _with_failed_predicates(domain, _FluentBlocks(streams), streams, "the fluent stream", axioms=False)
