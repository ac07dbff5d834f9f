"""Per-stream priors that steer ordering and effort (the reference's `stream_info`).

Accepts the keyword names PDDLStream programs pass (`StreamInfo(p_success=..., overhead=..., eager=...)`,
`FunctionInfo(opt_fn=...)`, `negate=True`); the ones whose behaviour we do not implement are refused by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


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
    opt_gen_fn: Any = None  # PDDLStream's optimistic output generator: not implemented (refused)
    simultaneous: bool = False  # accepted, no effect (PDDLStream: evaluate together with the plan's other steps)
    verbose: bool = True  # accepted, no effect

    def __post_init__(self):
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
        if self.opt_gen_fn is not None:
            raise ValueError("StreamInfo(opt_gen_fn=...) is not supported: llmtamp gives every stream instance one "
                             "optimistic output tuple")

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
    if opt_gen is not None and not _per_instance_optimism(opt_gen):
        raise ValueError(f"stream_info[{name!r}]: opt_gen_fn={_describe(opt_gen)} is not supported: llmtamp gives every stream "
                         "instance its own optimistic output tuple (PDDLStream's PartialInputs(unique=True))")
    defer = fields.pop("defer_fn", None)
    if defer is not None and not _never_defers(defer):
        raise ValueError(f"stream_info[{name!r}]: defer_fn (PDDLStream's deferred stream evaluation) is not supported")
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


def _per_instance_optimism(opt_gen: Any) -> bool:
    """PDDLStream's PartialInputs with no partial inputs and no test: unique=True is what llmtamp does (one
    optimistic output tuple per instance); unique=False is the default every PDDLStream info carries, read as no
    preference. Partial inputs, a test or a custom generator are not implemented."""
    fields = vars(opt_gen) if hasattr(opt_gen, "__dict__") else {}
    if not {"inputs", "unique", "test"} <= set(fields) or tuple(fields["inputs"]) != ():
        return False
    test = fields["test"]
    return callable(test) and test() is True


def _never_defers(defer_fn: Callable[..., Any]) -> bool:
    """PDDLStream's never_defer answers False for anything; its other defer functions need a result."""
    try:
        return defer_fn(None) is False
    except Exception:
        return False
