"""Per-stream priors that steer ordering and effort (the reference's `stream_info`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StreamInfo:
    p_success: float = 1.0 - 1e-6  # prior chance that one call yields something
    overhead: float = 1e-6  # expected seconds per call
    eager: bool | None = None  # evaluate on real facts every iteration (default: True for functions only)
    effort: float | None = None  # fixed planning effort; None = derived from p_success and overhead
    max_calls: int | None = None  # calls an instance may get before it counts as exhausted
    opt_value: float = 1.0  # optimistic value of a :function (a lower bound)

    def __post_init__(self):
        if not 0.0 <= self.p_success <= 1.0:
            raise ValueError(f"p_success must be in [0, 1], got {self.p_success}")
        if self.overhead < 0:
            raise ValueError(f"overhead must be >= 0, got {self.overhead}")
