"""The run's clock: its start, its time limit, and the check that ends the run when the time is up."""

from __future__ import annotations

import math

from llmtamp import timebase


class Deadline(Exception):
    """Raised inside the run when its time is up."""


class Clock:
    """Started when the run starts (before the task is compiled: compiling and instantiating count too)."""

    def __init__(self, max_time: float = math.inf):
        self.start = timebase.perf_counter()
        self.max_time = max_time

    def elapsed(self) -> float:
        return timebase.perf_counter() - self.start

    def remaining(self) -> float:
        return self.max_time - self.elapsed()

    def check(self) -> None:
        """Raise Deadline once the time is up (called between stream calls, planner calls and joins)."""
        if self.remaining() <= 0:
            raise Deadline()


__all__ = ["Clock", "Deadline"]
