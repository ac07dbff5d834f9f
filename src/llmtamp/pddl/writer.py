"""PDDL writer: model -> text such that parse(write(x)) == x."""

from __future__ import annotations

from llmtamp.pddl.model import (
    Action,
    AddEffect,
    And,
    AndEffect,
    Atom,
    Axiom,
    DelEffect,
    Domain,
    Effect,
    Exists,
    Forall,
    ForallEffect,
    Formula,
    FuncTerm,
    Imply,
    Increase,
    Not,
    NumericFact,
    Or,
    Param,
    Problem,
    When,
)


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def write_params(params: tuple[Param, ...]) -> str:
    """A typed list. When any name has a type other than object, every name is written with its type: a bare name
    before `?b - box` would become a box. A list of object-typed names only is written bare, so untyped PDDL stays
    untyped."""
    if all(p.type == "object" for p in params):
        return " ".join(p.name for p in params)
    groups: list[str] = []
    run: list[str] = []
    for i, p in enumerate(params):
        run.append(p.name)
        if i + 1 == len(params) or params[i + 1].type != p.type:
            groups.append(f"{' '.join(run)} - {p.type}")
            run = []
    return " ".join(groups)


def write_formula(f: Formula) -> str:
    if isinstance(f, Atom):
        return str(f)
    if isinstance(f, Not):
        return f"(not {write_formula(f.arg)})"
    if isinstance(f, And):
        return "(and" + "".join(" " + write_formula(p) for p in f.parts) + ")"
    if isinstance(f, Or):
        return "(or" + "".join(" " + write_formula(p) for p in f.parts) + ")"
    if isinstance(f, Imply):
        return f"(imply {write_formula(f.cond)} {write_formula(f.then)})"
    if isinstance(f, (Exists, Forall)):
        kw = "exists" if isinstance(f, Exists) else "forall"
        return f"({kw} ({write_params(f.params)}) {write_formula(f.body)})"
    raise TypeError(f"not a formula: {f!r}")


def _value(v: float | FuncTerm) -> str:
    return str(v) if isinstance(v, FuncTerm) else _num(v)


def write_effect(e: Effect) -> str:
    if isinstance(e, AddEffect):
        return str(e.atom)
    if isinstance(e, DelEffect):
        return f"(not {e.atom})"
    if isinstance(e, AndEffect):
        return "(and" + "".join(" " + write_effect(p) for p in e.parts) + ")"
    if isinstance(e, When):
        return f"(when {write_formula(e.cond)} {write_effect(e.effect)})"
    if isinstance(e, ForallEffect):
        return f"(forall ({write_params(e.params)}) {write_effect(e.effect)})"
    if isinstance(e, Increase):
        return f"(increase {e.target} {_value(e.value)})"
    raise TypeError(f"not an effect: {e!r}")


def write_action(a: Action) -> str:
    return (
        f"  (:action {a.name}\n    :parameters ({write_params(a.params)})\n"
        f"    :precondition {write_formula(a.precondition)}\n    :effect {write_effect(a.effect)})"
    )


def write_axiom(ax: Axiom) -> str:
    head = " ".join([ax.name] + ([write_params(ax.params)] if ax.params else []))
    return f"  (:derived ({head})\n    {write_formula(ax.body)})"


def write_domain(d: Domain) -> str:
    lines = [f"(define (domain {d.name})"]
    if d.requirements:
        lines.append(f"  (:requirements {' '.join(d.requirements)})")
    if d.types:
        lines.append("  (:types " + " ".join(f"{t} - {p}" for t, p in d.types) + ")")
    if d.constants:
        lines.append(f"  (:constants {write_params(d.constants)})")
    if d.predicates:
        lines.append("  (:predicates")
        lines += [f"    ({' '.join([p.name] + ([write_params(p.params)] if p.params else []))})" for p in d.predicates]
        lines.append("  )")
    if d.functions:
        lines.append("  (:functions " + " ".join(f"({' '.join([f.name] + ([write_params(f.params)] if f.params else []))})" for f in d.functions) + ")")
    lines += [write_axiom(ax) for ax in d.axioms]
    lines += [write_action(a) for a in d.actions]
    lines.append(")")
    return "\n".join(lines) + "\n"


def write_fact(f: Atom | NumericFact) -> str:
    if isinstance(f, NumericFact):
        return f"(= {f.term} {_num(f.value)})"
    return str(f)


def write_problem(p: Problem) -> str:
    lines = [f"(define (problem {p.name})", f"  (:domain {p.domain_name})"]
    if p.requirements:
        lines.append(f"  (:requirements {' '.join(p.requirements)})")
    if p.objects:
        lines.append(f"  (:objects {write_params(p.objects)})")
    lines.append("  (:init")
    lines += [f"    {write_fact(f)}" for f in p.init]
    lines.append("  )")
    lines.append(f"  (:goal {write_formula(p.goal)})")
    if p.metric:
        lines.append(f"  (:metric {p.metric[0]} {p.metric[1]})")
    lines.append(")")
    return "\n".join(lines) + "\n"
