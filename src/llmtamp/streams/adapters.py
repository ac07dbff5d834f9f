"""Adapters that turn user callables into the engine's one internal generator contract.

Internal contract: ``gen_fn(*input_values)`` returns an iterator; each ``next()`` yields a *list* of output
tuples (possibly empty: "this call produced nothing"); ``StopIteration`` means the instance is exhausted.
Tests (streams without outputs) yield ``[()]`` for true and ``[]`` for false.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

OutputList = list[tuple]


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

    def make(*inputs):
        for batch in fn(*inputs):
            yield [] if batch is None else [_as_tuple(t) for t in batch]

    return StreamFn(make, "list_gen", fn)


def from_gen_fn(fn: Callable[..., Iterable[tuple | None]]) -> StreamFn:
    """`fn(*inputs)` is a generator of output tuples (``None`` = this call produced nothing)."""

    def make(*inputs):
        for item in fn(*inputs):
            yield [] if item is None else [_as_tuple(item)]

    return StreamFn(make, "gen", fn)


def from_sampler(fn: Callable[..., tuple | None], max_attempts: int | None = None) -> StreamFn:
    """`fn(*inputs)` returns one tuple or ``None`` per call; called again on every request.

    With `max_attempts`, the instance is exhausted after that many calls.
    """

    def make(*inputs):
        calls = 0
        while max_attempts is None or calls < max_attempts:
            calls += 1
            item = fn(*inputs)
            yield [] if item is None else [_as_tuple(item)]

    return StreamFn(make, "sampler", fn)


def from_list_fn(fn: Callable[..., Iterable[tuple] | None]) -> StreamFn:
    """`fn(*inputs)` returns the complete list of outputs in one call."""

    def make(*inputs):
        out = fn(*inputs)
        yield [] if out is None else [_as_tuple(t) for t in out]

    return StreamFn(make, "list_fn", fn)


def from_fn(fn: Callable[..., tuple | None]) -> StreamFn:
    """`fn(*inputs)` returns one output tuple, or ``None`` when there is none; called once per input."""

    def make(*inputs):
        out = fn(*inputs)
        yield [] if out is None else [_as_tuple(out)]

    return StreamFn(make, "fn", fn)


def from_test(fn: Callable[..., bool]) -> StreamFn:
    """`fn(*inputs)` returns a bool; a test is evaluated once per input."""

    def make(*inputs):
        yield [()] if fn(*inputs) else []

    return StreamFn(make, "test", fn)
