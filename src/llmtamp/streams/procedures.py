"""Calling an optimizer's procedure: its answers read as assignments, facts and infeasible sets, and a component
stream's callable (the procedure on one component's own facts).

A procedure is `procedure(outputs, facts, hint)` (algorithms/optimizers.py says what the focused family passes);
it may answer PDDLStream's OptimizerOutput (read by its attributes), a list of assignment tuples, None, or an
iterator of those. This is the stream side of `:optimizer`, apart from the engine's combining of a plan's
components, so that a task can bind its procedures without the engine's plan machinery.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from llmtamp.errors import ConfigError
from llmtamp.streams.adapters import LastBatch, StreamFn, WildOutput
from llmtamp.streams.definitions import OptimizerDef, StreamDef

MINIMIZE = "minimize"  # PDDLStream's Minimize(term) prefix, as its procedures test it


class Outcome:
    """One answer of a procedure, normalized: PDDLStream's OptimizerOutput (duck-typed by `assignments`), a list
    of assignment tuples, or None (nothing)."""

    def __init__(self, answer: Any):
        if answer is None:
            answer = []
        if hasattr(answer, "assignments"):
            self.assignments = [tuple(a) for a in (answer.assignments or [])]
            self.facts = [tuple(f) for f in (getattr(answer, "facts", None) or [])]
            self.infeasible = [frozenset(s) for s in (getattr(answer, "infeasible", None) or [])]
        elif isinstance(answer, (list, tuple)):
            self.assignments = [tuple(a) for a in answer]
            self.facts, self.infeasible = [], []
        else:
            raise TypeError(f"an optimizer returned {type(answer).__name__}: {answer!r}; expected an OptimizerOutput, "
                            "a list of assignment tuples or None")


def answers(procedure: Any, outputs: list[str], facts: list[tuple], hint: dict) -> Iterator[tuple[Outcome, bool]]:
    """The procedure's answers in turn, each with whether it is the last: an iterator it returns (PDDLStream's
    `from_list_fn` wraps one answer in a generator whose `enumerated` says so), else its one return value."""
    fn = procedure.fn if isinstance(procedure, StreamFn) else procedure
    out = fn(outputs, facts, hint=hint)
    if isinstance(out, Iterator):
        for item in out:
            yield Outcome(item), bool(getattr(out, "enumerated", False))
    else:
        yield Outcome(out), True


def ground(atoms: list[tuple], values: dict[str, Any]) -> list[tuple]:
    """Facts over parameters with the input parameters given their values (the outputs stay `?o` names)."""
    def term(t: Any) -> Any:
        if isinstance(t, tuple):
            return tuple(term(x) for x in t)
        return values.get(t, t) if isinstance(t, str) else t
    return [term(f) for f in atoms]


def batch(outcome: Outcome, arity: int, last: bool) -> list | WildOutput:
    """The engine's batch for one answer: its assignments (a test's: passed or not), with its facts as a wild
    stream's; a last answer without facts ends the instance."""
    values = list(outcome.assignments) if arity else [()] if outcome.assignments else []
    if outcome.facts and values:
        return WildOutput(values, outcome.facts)
    return LastBatch(values) if last else values


def component_fn(procedure: Any, stream: StreamDef) -> StreamFn:
    """A component called alone (PDDLStream's ComponentStream: the procedure on its own facts). The focused
    family never calls it (combine_optimizers does); an eager or p_success=0 component is evaluated this way."""
    def make(*input_values: Any, **kw: Any) -> Iterator[Any]:
        values = dict(zip(stream.inputs, input_values))
        facts = ground([(a.pred,) + a.args for a in stream.certified], values)
        for outcome, last in answers(procedure, list(stream.outputs), facts, {}):
            yield batch(outcome, len(stream.outputs), last)

    return StreamFn(make, "optimizer", procedure)


def bind_procedures(optimizers: tuple[OptimizerDef, ...], given: dict[str, Any]) -> dict[str, Any]:
    """Each optimizer's procedure from the stream map (its NAME), checked callable."""
    out: dict[str, Any] = {}
    for opt in optimizers:
        fn = given.get(opt.name)
        if fn is None:
            raise ConfigError(f"stream_map has no procedure for optimizer {opt.name!r}")
        if not callable(fn) and not isinstance(fn, StreamFn):
            raise ConfigError(f"optimizer {opt.name!r} maps to {type(fn).__name__}, not a callable")
        out[opt.name] = fn
    return out
