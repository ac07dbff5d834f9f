"""Streams whose domain names a fluent predicate (PDDLStream's exogenous streams), compiled to axioms.

Such a stream's certified facts hold only in states where its fluent domain conditions hold (e.g. a grasp
can be computed once the block was scanned, `(Scanned ?b)`, a fact an action adds). The stream is
instantiated on its static domain alone and certifies a record `exo-result--STREAM(inputs outputs)`; every use of a
certified predicate P in the domain reads the derived `exo--P` instead, which holds when P holds or when
some record of the stream holds together with its fluent conditions in the current state. As in PDDLStream
(which compiles them the same way), the stream's callable receives only its inputs.

Where such a stream's facts feed other streams' domains (PDDLStream's examples/advanced/exogenous: an IK
solution on an observed pose feeds motion planning), those streams are exogenous too, as in PDDLStream's
`compile_to_exogenous_axioms`: stream domains read a static `fut--P` instead of P (certified by the exogenous
streams next to their record, and by the rule `fut--P` from every P fact), so they are instantiated on the
results regardless of the state, and the record axiom of a stream resting on them also asks `exo--D` of those
domain facts, so its facts hold only where the whole chain's fluent conditions do. `Task.exogenous` names them;
a bound plan holds each of their results as a StreamAction where its fluent conditions first hold (defer.py).
"""

from __future__ import annotations

import dataclasses

from llmtamp.errors import ConfigError
from llmtamp.pddl.model import (
    And,
    Atom,
    Axiom,
    Domain,
    Effect,
    Exists,
    Formula,
    Imply,
    Not,
    Or,
    Param,
    PredicateDef,
)
from llmtamp.pddl.walk import map_effect
from llmtamp.streams.definitions import StreamDef

EXO_PREFIX = "exo--"
FUTURE_PREFIX = "fut--"
RECORD_PREFIX = "exo-result--"  # apart from exo--P: a stream may share its name with a predicate it certifies


def _rename(f: Formula, names: dict[str, str]) -> Formula:
    if isinstance(f, Atom):
        return Atom(names[f.pred], f.args) if f.pred in names else f
    if isinstance(f, Not):
        return Not(_rename(f.arg, names))
    if isinstance(f, (And, Or)):
        return type(f)(tuple(_rename(p, names) for p in f.parts))
    if isinstance(f, Imply):
        return Imply(_rename(f.cond, names), _rename(f.then, names))
    return type(f)(f.params, _rename(f.body, names))  # Exists, Forall


def _rename_effect(e: Effect, names: dict[str, str]) -> Effect:
    return map_effect(e, condition=lambda f: _rename(f, names))


def _use_axiom(stream: StreamDef, atom: Atom, record: Atom, conditions: tuple[Atom, ...]) -> Axiom:
    """exo--P(?a0..) <- exists(other vars) record(...) and the conditions, with P's arguments bound."""
    head = tuple(Param(f"?a{j}") for j in range(len(atom.args)))
    var: dict[str, str] = {}
    eqs: list[Formula] = []
    for j, t in enumerate(atom.args):
        h = f"?a{j}"
        if t.startswith("?") and t not in var:
            var[t] = h
        else:
            eqs.append(Atom("=", (h, var.get(t, t))))
    params = stream.inputs + stream.outputs
    inner = tuple(Param(v) for v in params if v not in var)
    sub = lambda a: Atom(a.pred, tuple(var.get(t, t) for t in a.args))  # noqa: E731
    body: Formula = And((sub(record),) + tuple(sub(a) for a in conditions) + tuple(eqs))
    if inner:
        body = Exists(inner, body)
    return Axiom(EXO_PREFIX + atom.pred, head, body)


def _exogenous(streams: list[StreamDef], fluent_preds: set[str]) -> list[StreamDef]:
    """Streams with fluent domain conditions, and those whose domains rest on their facts (to a fixpoint)."""
    exo = [s for s in streams if any(a.pred in fluent_preds for a in s.domain)]
    while True:
        certified = {a.pred for s in exo for a in s.certified}
        more = [s for s in streams if s not in exo and any(a.pred in certified for a in s.domain)]
        if not more:
            return exo
        exo += more


def compile_exogenous(domain: Domain, streams: list[StreamDef],
                      fluent_preds: set[str]) -> tuple[Domain, list[StreamDef], dict[str, tuple[Atom, ...]]]:
    """Rewrite `domain` and `streams` so that streams with fluent domain conditions certify per state; also
    the exogenous streams by name, each with its fluent domain conditions (none for one resting on others)."""
    exo = _exogenous(streams, fluent_preds)
    if not exo:
        return domain, streams, {}
    certified = {a.pred for s in exo for a in s.certified}
    in_domains = {a.pred for s in exo for a in s.domain} & certified  # read as fut--P by stream domains
    for s in exo:
        why = None
        if s.kind not in ("stream", "test") or s.fluents:
            why = f"a {s.kind}{' with :fluents' if s.fluents else ''}"
        elif any(a.pred in fluent_preds for a in s.certified):
            why = "it certifies a fluent predicate"
        elif set(s.inputs) - {t for a in s.domain if a.pred not in fluent_preds for t in a.args}:
            why = "some input occurs only in fluent conditions"
        if why:
            raise ConfigError(f"stream {s.name!r} has fluent domain conditions "
                              f"({', '.join(sorted({a.pred for a in s.domain if a.pred in fluent_preds}))}), "
                              f"or rests on a stream that has, supported only for streams and tests; here {why}")
    names = {p: EXO_PREFIX + p for p in certified}
    future = {p: FUTURE_PREFIX + p for p in in_domains}
    reserved = {RECORD_PREFIX + s.name for s in exo} | set(names.values()) | set(future.values())
    clash = reserved & ({p.name for p in domain.predicates} | {s.name for s in streams})
    if clash:
        raise ConfigError(f"predicate names {', '.join(sorted(clash))} are reserved for exogenous streams")
    arity = {p.name: len(p.params) for p in domain.predicates}
    axioms = [dataclasses.replace(ax, body=_rename(ax.body, names)) for ax in domain.axioms]
    preds = list(domain.predicates)
    rules = []
    for p in sorted(certified):
        # P itself still counts. Its head variables are named apart from the record axioms' (?a..), so an
        # explanation of an exo--P atom can tell which axiom proved it.
        head = tuple(Param(f"?p{j}") for j in range(arity[p]))
        axioms.append(Axiom(names[p], head, Atom(p, tuple(v.name for v in head))))
        preds.append(PredicateDef(names[p], head))
        if p in future:  # every P fact is also a fut--P fact, for the stream domains that read it
            preds.append(PredicateDef(future[p], head))
            args = tuple(v.name for v in head)
            rules.append(StreamDef(future[p], "rule", args, (Atom(p, args),), certified=(Atom(future[p], args),)))
    conditions: dict[str, tuple[Atom, ...]] = {}
    out = []
    for s in streams:
        if s not in exo:
            out.append(s)
            continue
        record = Atom(RECORD_PREFIX + s.name, s.inputs + s.outputs)
        preds.append(PredicateDef(record.pred, tuple(Param(v) for v in record.args)))
        fluent = tuple(a for a in s.domain if a.pred in fluent_preds)
        resting = tuple(Atom(names[a.pred], a.args) for a in s.domain if a.pred in certified)
        axioms.extend(_use_axiom(s, a, record, fluent + resting) for a in s.certified)
        conditions[s.name] = fluent
        static = tuple(Atom(future[a.pred], a.args) if a.pred in future else a
                       for a in s.domain if a.pred not in fluent_preds)
        out.append(dataclasses.replace(s, domain=static, certified=(record,) + tuple(
            Atom(future[a.pred], a.args) for a in s.certified if a.pred in future)))
    actions = tuple(dataclasses.replace(a, precondition=_rename(a.precondition, names), effect=_rename_effect(a.effect, names))
                    for a in domain.actions)
    return (dataclasses.replace(domain, actions=actions, axioms=tuple(axioms), predicates=tuple(preds)), out + rules,
            conditions)


__all__ = ["EXO_PREFIX", "FUTURE_PREFIX", "compile_exogenous"]
