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
    p_success: float = 1.0 - 1e-6  # prior chance that one call yields something; 0: never assumed optimistically
    overhead: float = 1e-6  # expected seconds per call
    eager: bool | None = None  # evaluate on real facts every iteration (default: True for functions only)
    effort: float | None = None  # fixed planning effort; None = derived from p_success and overhead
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
