"""Which stream evaluations of a plan may wait until a replanning action (PDDLStream's `defer_fn`).

A stream's `StreamInfo(defer_fn=...)` is asked, for each result of a bound stream plan, whether that result may be
left unevaluated; only results needed at or after the plan's first action named in `solve(replan_actions=...)`
are then left out of the evaluation (algorithms/defer.py). Without replan actions no result waits, whatever the
defer function says, as in PDDLStream (its replan step is then one past the plan), unless the plan rests on an
exogenous stream's result that applies only after its first action (PDDLStream then replans there).

A defer function is called as `defer_fn(query, bound_objects=...)`: `query` is a `DeferQuery` (the attributes
PDDLStream's own defer functions read of its results) and `bound_objects` the optimistic objects the evaluated
part of the plan binds. The functions here are llmtamp's own implementations of PDDLStream's; `as_defer_fn` maps
PDDLStream's functions (from `pddlstream.language.external`) to them, since those test object identity against
PDDLStream's classes.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import Any

from llmtamp.errors import ConfigError

DeferFn = Callable[..., Any]


@dataclass(frozen=True)
class DeferQuery:
    """One result of a stream plan, as a defer function sees it."""

    name: str  # the stream's name
    inputs: tuple[str, ...]  # its input parameters, e.g. ('?q1', '?q2')
    input_objects: tuple[str, ...]  # the plan's objects for them; optimistic ones start with '#'
    refined: bool  # its outputs are the instance's own objects, not shared with other instances (PartialInputs)

    def is_refined(self) -> bool:
        return self.refined

    def unbound(self, obj: str, bound_objects: Collection[str]) -> bool:
        """An optimistic input that no evaluated result of the plan binds."""
        return obj.startswith("#") and obj not in bound_objects


def never_defer(query: DeferQuery, bound_objects: Collection[str] = frozenset()) -> bool:
    """Evaluate before the plan is returned (the default)."""
    return False


def defer_shared(query: DeferQuery, bound_objects: Collection[str] = frozenset()) -> bool:
    """Always deferrable."""
    return True


def defer_unique(query: DeferQuery, bound_objects: Collection[str] = frozenset()) -> bool:
    """Deferrable once the result's outputs are its own (refined) objects."""
    return query.is_refined()


def get_defer_any_unbound(unique: bool = False) -> DeferFn:
    """Deferrable when some input is optimistic and not bound by the evaluated part of the plan."""

    def defer_any_unbound(query: DeferQuery, bound_objects: Collection[str] = frozenset()) -> bool:
        if unique and not query.is_refined():
            return False
        return any(query.unbound(o, bound_objects) for o in query.input_objects)

    return defer_any_unbound


def get_defer_all_unbound(inputs: str = "", unique: bool = False) -> DeferFn:
    """Deferrable when every input named in `inputs` (space-separated parameters; none: always) is optimistic and
    not bound by the evaluated part of the plan."""
    selected = tuple(p.lower() for p in inputs.split())

    def defer_all_unbound(query: DeferQuery, bound_objects: Collection[str] = frozenset()) -> bool:
        if unique and not query.is_refined():
            return False
        by_param = dict(zip(query.inputs, query.input_objects))
        missing = [p for p in selected if p not in by_param]
        if missing:
            raise ConfigError(f"defer_fn of {query.name}: no input {' '.join(missing)}")
        return all(query.unbound(by_param[p], bound_objects) for p in selected)

    return defer_all_unbound


def as_defer_fn(name: str, fn: Any) -> DeferFn:
    """`fn` as a defer function over DeferQuery: ours unchanged, PDDLStream's own ones (never_defer, defer_shared,
    defer_unique, get_defer_any_unbound(...), get_defer_all_unbound(...)) as ours with the same arguments, any other
    callable as it is (called with a DeferQuery)."""
    if not callable(fn):
        raise ConfigError(f"stream_info[{name!r}]: defer_fn must be callable, got {type(fn).__name__}")
    module = str(getattr(fn, "__module__", "") or "")
    if module == __name__ or module.split(".")[-2:] != ["language", "external"]:
        return fn
    code = getattr(fn, "__code__", None)
    cells = dict(zip(code.co_freevars, (c.cell_contents for c in fn.__closure__ or ()))) if code else {}
    kind = code.co_name if code else ""
    if kind == "defer_any_unbound" and set(cells) <= {"unique"}:
        return get_defer_any_unbound(bool(cells.get("unique", False)))
    if kind == "defer_all_unbound" and set(cells) <= {"inputs", "unique"}:
        inputs = cells.get("inputs", ())
        return get_defer_all_unbound(" ".join(inputs) if isinstance(inputs, tuple) else str(inputs),
                                     bool(cells.get("unique", False)))
    answer = _probe(fn)
    if answer is False:
        return never_defer
    if answer is True:
        return defer_shared
    if answer is _REFINED:
        return defer_unique
    raise ConfigError(f"stream_info[{name!r}]: PDDLStream's defer_fn {kind or fn!r} is not one llmtamp knows")


_REFINED = object()


class _Probe:
    """Tells PDDLStream's argument-free defer lambdas apart: defer_unique answers what is_refined() gives."""

    def is_refined(self) -> object:
        return _REFINED


def _probe(fn: DeferFn) -> object:
    try:
        return fn(_Probe())
    except Exception:
        return None
