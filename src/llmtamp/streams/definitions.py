"""Stream-file model: what each external declares (inputs, domain, outputs, certified facts)."""

from __future__ import annotations

from dataclasses import dataclass, field

from llmtamp.pddl.model import Atom, FuncTerm

KINDS = ("stream", "test", "function", "predicate", "rule")


@dataclass(frozen=True)
class StreamDef:
    """One external of a stream file.

    kind: "stream" (has outputs), "test" (no outputs), "function" (numeric `head`), "predicate" (boolean
    external certifying `head`, treated as a negated test), "rule" (always-true test).
    """

    name: str
    kind: str
    inputs: tuple[str, ...]
    domain: tuple[Atom, ...]
    outputs: tuple[str, ...] = ()
    certified: tuple[Atom, ...] = ()
    fluents: tuple[str, ...] = ()
    head: FuncTerm | Atom | None = None  # functions and predicates
    wild: bool = False  # a :wild-stream: each call may also return facts beyond :certified
    # a component of `(:optimizer NAME ...)`: its :variables (a stream) or one :constraint (a test); the engine
    # never calls it alone, it combines a plan's components into one call of the optimizer (algorithms/optimizers.py)
    optimizer: str | None = None

    @property
    def is_test(self) -> bool:
        return not self.outputs and self.kind in ("test", "predicate", "rule")


@dataclass(frozen=True)
class OptimizerDef:
    """`(:optimizer NAME ...)`: one procedure (the stream map's NAME) that assigns the variables of its
    components together, subject to the constraints a plan uses, minimising the plan's :objective functions."""

    name: str
    components: tuple[str, ...]  # the StreamDef names of its :variables and :constraint entries
    objectives: tuple[str, ...] = ()  # :function names whose plan terms the procedure minimises


@dataclass(frozen=True)
class StreamFile:
    name: str
    streams: tuple[StreamDef, ...]
    undeclared: tuple[tuple[str, int], ...] = ()  # predicates used here that the domain does not declare -> arity
    # every atom of the file(s) in reading order, (predicate, arity, file, line, col): check_arities checks them
    # against the domain without reading the text again
    atom_uses: tuple[tuple[str, int, str | None, int | None, int | None], ...] = field(default=(), compare=False,
                                                                                      repr=False)
    optimizers: tuple[OptimizerDef, ...] = ()

    def get(self, name: str) -> StreamDef | None:
        return next((s for s in self.streams if s.name == name), None)
