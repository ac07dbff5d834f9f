"""Per-stream priors that steer ordering and effort (the reference's `stream_info`).

Accepts the keyword names PDDLStream programs pass (`StreamInfo(p_success=..., overhead=..., eager=...)`,
`FunctionInfo(opt_fn=...)`, `negate=True`, `opt_gen_fn=PartialInputs(...)`, `defer_fn=...`); the ones whose
behaviour we do not implement are refused by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from llmtamp.errors import ConfigError
from llmtamp.streams.defer import as_defer_fn


@dataclass(frozen=True)
class PartialInputs:
    """Which optimistic objects a stream's instances share before they are refined (PDDLStream's PartialInputs).

    Under `engine.optimistic_objects = pddlstream` an instance of a stream with outputs first offers, for each
    output parameter, one object shared by every instance of the stream that agrees on the `inputs` named here
    (`''`: all its instances share it, `#o<k>`); a plan using it refines the instances it used to objects of their
    own. `unique=True` skips the shared level (PDDLStream's `PartialInputs(unique=True)`).
    """

    inputs: str | tuple[str, ...] = ""  # space-separated input parameters, e.g. "?r" (or a tuple of them)
    unique: bool = False

    def __post_init__(self) -> None:
        names = self.inputs.split() if isinstance(self.inputs, str) else self.inputs
        if not isinstance(names, (tuple, list)) or not all(isinstance(n, str) and n.startswith("?") for n in names):
            raise ConfigError(f"PartialInputs(inputs=...) takes '?parameter' names, got {self.inputs!r}")
        object.__setattr__(self, "inputs", tuple(n.lower() for n in names))
        if not isinstance(self.unique, bool):
            raise ConfigError(f"PartialInputs(unique=...) must be true or false, got {self.unique!r}")


@dataclass(frozen=True)
class StreamInfo:
    """What the engine assumes of one stream or function before calling it (PDDLStream's StreamInfo and
    FunctionInfo): its chance of success, cost per call, eagerness, effort and call budget."""

    p_success: float = 1.0 - 1e-6  # prior chance that one call yields something; 0: never assumed optimistically
    overhead: float = 1e-6  # expected seconds per call
    eager: bool | None = None  # evaluate on real facts every iteration (default: True for functions only)
    effort: float | None = None  # fixed effort (algorithms/effort.py); None = derived from p_success and overhead
    max_calls: int | None = None  # calls an instance may get before it counts as exhausted
    opt_value: float = 1.0  # optimistic value of a :function (a lower bound)
    opt_fn: Callable[..., Any] | None = None  # optimistic value of a :function from its (optimistic) inputs
    negate: bool = False  # PDDLStream's negated test; here every test that is only used negated is one
    # the optimistic outputs of an instance before its real call (PDDLStream's opt_gen_fn): a PartialInputs
    # (None: PartialInputs(), PDDLStream's default), or a callable of the input values that yields lists of
    # output tuples, each tuple one optimistic result whose values name its objects at the shared level
    opt_gen_fn: PartialInputs | Callable[..., Any] | None = None
    # whether a result of the plan may stay unevaluated until the plan's first replanning action (PDDLStream's
    # defer_fn; streams/defer.py): a callable (query, bound_objects=...) -> bool; None: never_defer. It matters
    # only with solve(replan_actions=...) or exogenous streams, as in PDDLStream
    defer_fn: Callable[..., Any] | None = None
    simultaneous: bool = False  # accepted, no effect (PDDLStream: evaluate together with the plan's other steps)
    verbose: bool = True  # accepted, no effect

    def __post_init__(self) -> None:
        if self.p_success is None:
            object.__setattr__(self, "p_success", 1.0 - 1e-6)  # PDDLStream's "unknown"
        if self.overhead is None:
            object.__setattr__(self, "overhead", 1e-6)
        if not 0.0 <= self.p_success <= 1.0:
            raise ValueError(f"p_success must be in [0, 1], got {self.p_success}")
        if self.overhead < 0:
            raise ValueError(f"overhead must be >= 0, got {self.overhead}")
        if self.effort is not None and not self.effort >= 0:
            raise ValueError(f"effort must be a number >= 0 (inf: never optimistic), got {self.effort}")
        if self.opt_gen_fn is not None and not isinstance(self.opt_gen_fn, PartialInputs) and not callable(self.opt_gen_fn):
            raise ConfigError(f"StreamInfo(opt_gen_fn=...) must be a PartialInputs or a callable, got "
                              f"{type(self.opt_gen_fn).__name__}")
        if self.defer_fn is not None:
            object.__setattr__(self, "defer_fn", as_defer_fn("StreamInfo(defer_fn=...)", self.defer_fn))

    def optimistic_value(self, input_values: list) -> float:
        """The value a :function takes before its real evaluation."""
        if self.opt_fn is None:
            return self.opt_value
        value = self.opt_fn(*input_values)
        return float(value) if value is not None and value is not False else float("inf")


FunctionInfo = StreamInfo  # PDDLStream's name for a function's info; same fields here


# PDDLStream info attributes that mean "no preference" at these values (its constructors' defaults); estimate=True
# (PerformanceInfo: p_success, overhead and effort learned from statistics saved by earlier runs) is refused
_NEUTRAL = {"eager_skeleton": False, "simultaneous": False, "estimate": False}


def as_stream_info(name: str, info: Any) -> StreamInfo:
    """`info` as our StreamInfo: ours unchanged, or a PDDLStream StreamInfo/FunctionInfo object (duck-typed by
    its attributes). Its fields we do not implement are refused by name, never dropped."""
    if isinstance(info, StreamInfo):
        return info
    fields = dict(vars(info)) if hasattr(info, "__dict__") else None
    if fields is None:
        raise TypeError(f"stream_info[{name!r}] must be a StreamInfo, got {type(info).__name__}")
    kept: dict[str, Any] = {}
    fields.pop("verbose", None)  # PDDLStream's printing switch
    for key in ("p_success", "overhead", "eager", "opt_fn", "negate"):
        if key in fields:
            kept[key] = fields.pop(key)
    effort = fields.pop("effort", fields.pop("effort_fn", None))
    if callable(effort):
        raise ValueError(f"stream_info[{name!r}]: an effort function (effort_fn) is not supported; give a number")
    if effort is not None:
        kept["effort"] = float(effort)
    opt_gen = fields.pop("opt_gen_fn", None)
    if opt_gen is not None:
        kept["opt_gen_fn"] = _as_opt_gen_fn(name, opt_gen)
    defer = fields.pop("defer_fn", None)
    if defer is not None:
        kept["defer_fn"] = as_defer_fn(name, defer)
    for key, neutral in _NEUTRAL.items():
        if key in fields and fields.pop(key) != neutral:
            raise ValueError(f"stream_info[{name!r}]: {key} is not supported")
    if fields:
        raise ValueError(f"stream_info[{name!r}] has fields llmtamp does not implement: {', '.join(sorted(fields))}")
    return StreamInfo(**kept)


def _describe(value: Any) -> str:
    """`value` for a message: its repr, or its name where the repr carries a memory address (the message would
    change from run to run)."""
    text = repr(value)
    if " at 0x" not in text:
        return text
    name = getattr(value, "__qualname__", None)
    return name if isinstance(name, str) else type(value).__name__


def _as_opt_gen_fn(name: str, opt_gen: Any) -> PartialInputs | Callable[..., Any]:
    """A PDDLStream opt_gen_fn as ours: its PartialInputs (duck-typed by `inputs` and `unique`; a `test` other
    than the always-true default is refused), or a custom generator function as it is."""
    if isinstance(opt_gen, PartialInputs):
        return opt_gen
    fields = vars(opt_gen) if hasattr(opt_gen, "__dict__") else {}
    if {"inputs", "unique"} <= set(fields):
        test = fields.get("test")
        if test is not None and not (callable(test) and _always_true(test)):
            raise ValueError(f"stream_info[{name!r}]: PartialInputs(test=...) is not supported")
        inputs = fields["inputs"]
        return PartialInputs(inputs if isinstance(inputs, str) else tuple(inputs), bool(fields["unique"]))
    if callable(opt_gen):
        return opt_gen
    raise ValueError(f"stream_info[{name!r}]: opt_gen_fn={_describe(opt_gen)} is neither a PartialInputs nor a callable")


def _always_true(test: Callable[..., Any]) -> bool:
    try:
        return test() is True
    except Exception:
        return False
