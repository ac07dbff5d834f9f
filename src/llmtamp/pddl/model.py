"""PDDL domain and problem model: frozen dataclasses, names lower-cased, terms as strings ('?x' = variable)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union


def is_var(term: str) -> bool:
    return term.startswith("?")


@dataclass(frozen=True)
class Param:
    name: str
    type: str = "object"


# ---- formulas -------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Atom:
    pred: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"({' '.join((self.pred,) + self.args)})"


@dataclass(frozen=True)
class Not:
    arg: "Formula"

    def __str__(self) -> str:
        return f"(not {self.arg})"


@dataclass(frozen=True)
class And:
    parts: tuple["Formula", ...] = ()


@dataclass(frozen=True)
class Or:
    parts: tuple["Formula", ...] = ()


@dataclass(frozen=True)
class Imply:
    cond: "Formula"
    then: "Formula"


@dataclass(frozen=True)
class Exists:
    params: tuple[Param, ...]
    body: "Formula"


@dataclass(frozen=True)
class Forall:
    params: tuple[Param, ...]
    body: "Formula"


Formula = Union[Atom, Not, And, Or, Imply, Exists, Forall]
TRUE = And(())

# ---- effects --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FuncTerm:
    name: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"({' '.join((self.name,) + self.args)})"


@dataclass(frozen=True)
class Increase:
    target: FuncTerm  # in practice (total-cost)
    value: Union[float, FuncTerm]


@dataclass(frozen=True)
class AddEffect:
    atom: Atom


@dataclass(frozen=True)
class DelEffect:
    atom: Atom


@dataclass(frozen=True)
class When:
    cond: Formula
    effect: "Effect"


@dataclass(frozen=True)
class ForallEffect:
    params: tuple[Param, ...]
    effect: "Effect"


@dataclass(frozen=True)
class AndEffect:
    parts: tuple["Effect", ...] = ()


Effect = Union[AddEffect, DelEffect, When, ForallEffect, AndEffect, Increase]


# ---- domain and problem ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PredicateDef:
    name: str
    params: tuple[Param, ...] = ()


@dataclass(frozen=True)
class FunctionDef:
    name: str
    params: tuple[Param, ...] = ()


@dataclass(frozen=True)
class Action:
    name: str
    params: tuple[Param, ...]
    precondition: Formula = TRUE
    effect: Effect = AndEffect(())


@dataclass(frozen=True)
class Axiom:
    """A derived predicate rule: (:derived (name params) body)."""

    name: str
    params: tuple[Param, ...]
    body: Formula


@dataclass(frozen=True)
class Domain:
    name: str
    requirements: tuple[str, ...] = ()
    types: tuple[tuple[str, str], ...] = ()  # (type, parent)
    constants: tuple[Param, ...] = ()
    predicates: tuple[PredicateDef, ...] = ()
    functions: tuple[FunctionDef, ...] = ()
    actions: tuple[Action, ...] = ()
    axioms: tuple[Axiom, ...] = ()

    def action(self, name: str) -> Action | None:
        name = name.lower()
        return next((a for a in self.actions if a.name == name), None)

    @property
    def derived_names(self) -> frozenset[str]:
        return frozenset(a.name for a in self.axioms)

    def predicate(self, name: str) -> PredicateDef | None:
        return next((p for p in self.predicates if p.name == name), None)

    def supertypes(self, t: str) -> list[str]:
        """`t` and all its ancestors, object last. A type declared with two parents (`a - b a - c`) has both, as
        in Fast Downward's translator."""
        parents = self._parents()
        out, seen, i = [t], {t}, 0
        while i < len(out):
            for p in parents.get(out[i], ()):
                if p not in seen:
                    seen.add(p)
                    out.append(p)
            i += 1
        if "object" in seen:
            out.remove("object")
        out.append("object")
        return out

    def _parents(self) -> dict[str, tuple[str, ...]]:
        cached = self.__dict__.get("_parents_cache")
        if cached is None:
            acc: dict[str, list[str]] = {}
            for t, p in self.types:
                acc.setdefault(t, []).append(p)
            cached = {t: tuple(ps) for t, ps in acc.items()}
            object.__setattr__(self, "_parents_cache", cached)
        return cached


@dataclass(frozen=True)
class NumericFact:
    term: FuncTerm
    value: float


@dataclass(frozen=True)
class Problem:
    name: str
    domain_name: str
    objects: tuple[Param, ...] = ()
    init: tuple[Atom | NumericFact, ...] = ()
    goal: Formula = TRUE
    metric: tuple[str, FuncTerm] | None = None  # ("minimize", (total-cost))
    requirements: tuple[str, ...] = field(default=())
