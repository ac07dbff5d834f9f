"""One way to visit effects, one way to rewrite them, and one way to visit formulas, so code that needs "every
leaf" does not hand-roll the recursion over And/When/Forall again (and forget a case)."""

from __future__ import annotations

from collections.abc import Callable, Iterator

from llmtamp.pddl.model import (
    AddEffect,
    And,
    AndEffect,
    Atom,
    DelEffect,
    Effect,
    Exists,
    Forall,
    ForallEffect,
    Formula,
    Imply,
    Increase,
    Not,
    Or,
    Param,
    When,
)

EffectLeaf = AddEffect | DelEffect | Increase


def effect_leaves(
    effect: Effect, conditions: tuple[Formula, ...] = (), params: tuple[Param, ...] = ()
) -> Iterator[tuple[EffectLeaf, tuple[Formula, ...], tuple[Param, ...]]]:
    """Every add, delete and increase leaf with the `when` conditions (outermost first) and the `forall`
    variables it sits under."""
    if isinstance(effect, AndEffect):
        for part in effect.parts:
            yield from effect_leaves(part, conditions, params)
    elif isinstance(effect, When):
        yield from effect_leaves(effect.effect, conditions + (effect.cond,), params)
    elif isinstance(effect, ForallEffect):
        yield from effect_leaves(effect.effect, conditions, params + effect.params)
    elif isinstance(effect, (AddEffect, DelEffect, Increase)):
        yield effect, conditions, params
    else:
        raise TypeError(f"not an effect: {effect!r}")


def effect_nodes(effect: Effect) -> Iterator[Effect]:
    """Every node of `effect`, pre-order: the and/when/forall nodes as well as the leaves (a `when` whose
    effect is empty is still seen)."""
    yield effect
    if isinstance(effect, AndEffect):
        for part in effect.parts:
            yield from effect_nodes(part)
    elif isinstance(effect, (When, ForallEffect)):
        yield from effect_nodes(effect.effect)
    elif not isinstance(effect, (AddEffect, DelEffect, Increase)):
        raise TypeError(f"not an effect: {effect!r}")


def map_effect(effect: Effect, *, increase: Callable[[Increase], Effect] | None = None,
               condition: Callable[[Formula], Formula] | None = None) -> Effect:
    """`effect` with the same and/when/forall structure, each (increase ...) leaf replaced by `increase(leaf)` and
    each `when` condition by `condition(cond)` (both default to unchanged); add and delete leaves are kept."""
    if isinstance(effect, AndEffect):
        return AndEffect(tuple(map_effect(p, increase=increase, condition=condition) for p in effect.parts))
    if isinstance(effect, When):
        cond = condition(effect.cond) if condition is not None else effect.cond
        return When(cond, map_effect(effect.effect, increase=increase, condition=condition))
    if isinstance(effect, ForallEffect):
        return ForallEffect(effect.params, map_effect(effect.effect, increase=increase, condition=condition))
    if isinstance(effect, Increase):
        return increase(effect) if increase is not None else effect
    if isinstance(effect, (AddEffect, DelEffect)):
        return effect
    raise TypeError(f"not an effect: {effect!r}")


def formula_nodes(f: Formula, negated: bool = False) -> Iterator[tuple[Formula, bool]]:
    """Every node of `f`, pre-order, with whether it is read negatively (under an odd number of `not`s or in the
    condition of an `imply`). Quantifier bodies keep the quantifier's polarity."""
    yield f, negated
    if isinstance(f, Atom):
        return
    if isinstance(f, Not):
        yield from formula_nodes(f.arg, not negated)
    elif isinstance(f, (And, Or)):
        for part in f.parts:
            yield from formula_nodes(part, negated)
    elif isinstance(f, Imply):
        yield from formula_nodes(f.cond, not negated)
        yield from formula_nodes(f.then, negated)
    elif isinstance(f, (Exists, Forall)):
        yield from formula_nodes(f.body, negated)
    else:
        raise TypeError(f"not a formula: {f!r}")


def conjuncts(f: Formula) -> tuple[Formula, ...]:
    """The parts of `f` with nested `and`s flattened (`f` itself when it is no conjunction)."""
    if not isinstance(f, And):
        return (f,)
    return tuple(q for p in f.parts for q in conjuncts(p))
