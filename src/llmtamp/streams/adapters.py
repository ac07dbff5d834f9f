"""Adapters that turn user callables into the engine's one internal generator contract.

Internal contract: ``gen_fn(*input_values)`` returns an iterator; each ``next()`` yields a *list* of output
tuples (possibly empty: "this call produced nothing"); ``StopIteration`` means the instance is exhausted.
Tests (streams without outputs) yield ``[()]`` for true and ``[]`` for false. A stream with `:fluents` is
called as ``gen_fn(*input_values, fluents=[fact, ...])`` (the state's facts of those predicates, over values).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

OutputList = list[tuple]


class LastBatch(list):
    """An output list after which the instance is exhausted (a callable that answers once)."""


class WildOutput(NamedTuple):
    """What one call of a stream may return besides its outputs: extra facts (PDDLStream's wild streams).

    `values` is the list of output tuples, `facts` a list of fact tuples over Python values that hold from
    now on (they need not be among the stream's certified facts).
    """

    values: list
    facts: list


@dataclass
class OptimizerOutput:
    """An `:optimizer` procedure's answer (PDDLStream's class of that name; llmtamp takes either, by these
    attributes): `assignments` (tuples in the order of its `outputs`), extra `facts` that hold, and `infeasible`
    sets of indices into the facts it was given that cannot hold together."""

    assignments: list[tuple] = field(default_factory=list)
    facts: list[tuple] = field(default_factory=list)
    infeasible: list[frozenset[int]] = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.assignments)


def as_wild(obj: Any) -> WildOutput | None:
    """`obj` as a WildOutput if it is one: ours, or PDDLStream's class of that name (duck-typed: `values`,
    `facts`, and its `actions`/`replan` flags, which we do not implement and refuse). None for anything else."""
    if isinstance(obj, WildOutput):
        return obj
    if isinstance(obj, (list, tuple)) or not (hasattr(obj, "values") and hasattr(obj, "facts")):
        return None
    if getattr(obj, "actions", None):
        raise TypeError("WildOutput(actions=...) is not supported: a stream cannot add actions")
    if getattr(obj, "replan", False):
        raise TypeError("WildOutput(replan=True) is not supported: llmtamp does not replan on a stream's request")
    return WildOutput(list(obj.values or []), list(obj.facts or []))


@dataclass(frozen=True)
class StreamFn:
    """A wrapped callable: `make(*inputs)` returns the internal iterator; `kind` says how it was wrapped."""

    make: Callable[..., Iterator[OutputList]]
    kind: str
    fn: Callable[..., Any]


def _as_tuple(value: Any) -> tuple:
    if isinstance(value, tuple):
        return value
    if isinstance(value, list):
        return tuple(value)
    raise TypeError(f"a stream output must be a tuple of values, got {type(value).__name__}: {value!r}")


def from_list_gen_fn(fn: Callable[..., Iterable[Iterable[tuple] | None]]) -> StreamFn:
    """`fn(*inputs)` is a generator of lists of output tuples."""

    def make(*inputs: Any, **kw: Any) -> Iterator[Any]:
        for batch in fn(*inputs, **kw):
            yield _as_batch(batch)

    return StreamFn(make, "list_gen", fn)


def from_gen_fn(fn: Callable[..., Iterable[tuple | None]]) -> StreamFn:
    """`fn(*inputs)` is a generator of output tuples (``None`` = this call produced nothing)."""

    def make(*inputs: Any, **kw: Any) -> Iterator[Any]:
        for item in fn(*inputs, **kw):
            wild = as_wild(item)
            if wild is not None:
                yield wild
            else:
                yield [] if item is None else [_as_tuple(item)]

    return StreamFn(make, "gen", fn)


def from_sampler(fn: Callable[..., tuple | None], max_attempts: int | None = None) -> StreamFn:
    """`fn(*inputs)` returns one tuple or ``None`` per call; called again on every request.

    With `max_attempts`, the instance is exhausted after that many calls.
    """

    def make(*inputs: Any, **kw: Any) -> Iterator[Any]:
        calls = 0
        while max_attempts is None or calls < max_attempts:
            calls += 1
            item = fn(*inputs, **kw)
            yield [] if item is None else [_as_tuple(item)]

    return StreamFn(make, "sampler", fn)


def from_list_fn(fn: Callable[..., Iterable[tuple] | None]) -> StreamFn:
    """`fn(*inputs)` returns the complete list of outputs in one call."""

    def make(*inputs: Any, **kw: Any) -> Iterator[Any]:
        out = fn(*inputs, **kw)
        yield [] if out is None else [_as_tuple(t) for t in out]

    return StreamFn(make, "list_fn", fn)


def from_fn(fn: Callable[..., tuple | None]) -> StreamFn:
    """`fn(*inputs)` returns one output tuple, or ``None`` when there is none; called once per input."""

    def make(*inputs: Any, **kw: Any) -> Iterator[Any]:
        out = fn(*inputs, **kw)
        yield [] if out is None else [_as_tuple(out)]

    return StreamFn(make, "fn", fn)


def from_callable(fn: Callable[..., Any]) -> StreamFn:
    """A plain callable as PDDLStream takes it: `fn(*inputs)` returns an iterator of output lists (PDDLStream's
    list-generator contract, e.g. what its `from_gen_fn` builds), or, called once, a bool (a test), a list of
    output tuples, one output tuple, or None (nothing). An iterator with a true `enumerated` attribute (a
    bounded generator) is exhausted after that call.
    """

    def make(*inputs: Any, **kw: Any) -> Iterator[Any]:
        out = fn(*inputs, **kw)
        if isinstance(out, bool):
            yield LastBatch([()] if out else [])
        elif out is None:
            yield LastBatch()
        elif as_wild(out) is not None:
            yield as_wild(out)
        elif isinstance(out, tuple):
            yield LastBatch([out])
        elif isinstance(out, list):
            yield LastBatch(_as_tuple(t) for t in out)
        elif isinstance(out, Iterator):
            for batch in out:
                batch = _as_batch(batch)
                if getattr(out, "enumerated", False) and not isinstance(batch, WildOutput):
                    batch = LastBatch(batch)
                yield batch
        else:
            raise TypeError(f"a stream callable returned {type(out).__name__}: {out!r}; expected an iterator, "
                            "a list of tuples, a tuple, a bool or None")

    return StreamFn(make, "callable", fn)


def _as_batch(batch: Any) -> Any:
    if batch is None:
        return []
    wild = as_wild(batch)
    if wild is not None:
        return wild
    if isinstance(batch, (list, tuple)):
        return [_as_tuple(t) for t in batch]
    raise TypeError(f"a list generator yielded {type(batch).__name__}: {batch!r}; expected a list of output tuples")


def from_test(fn: Callable[..., bool]) -> StreamFn:
    """`fn(*inputs)` returns a bool; a test is evaluated once per input."""

    def make(*inputs: Any, **kw: Any) -> Iterator[Any]:
        yield [()] if fn(*inputs, **kw) else []

    return StreamFn(make, "test", fn)
