"""The run's time base: the wall clock plus the LLM seconds a virtual clock (`llm.clock = virtual`) adds.

Under the virtual clock the simulated LLM does not wait its answers' latency; the backend adds it here
(`advance`) instead, so every reading the run takes of its time (the engine's `Clock`, the run's deadline, the
LLM calls' deadlines and timeouts, ADAPTIVE's wall-clock balance, the recorded LLM and run times) sees the
answer take as long as it drew, while the engine's own work still counts as measured. Without a virtual model
nothing advances it and these readings are the wall clock's.

The offset is the process's: it only grows, and a run reads differences of it, so runs one after another in one
process are unaffected by each other. Two runs on a virtual clock at the same time in one process would see each
other's LLM seconds; the harness runs each run in a process of its own, `execute` one run.
"""

from __future__ import annotations

import threading
import time

_lock = threading.Lock()
_offset = 0.0


def monotonic() -> float:
    """`time.monotonic()` plus the virtual seconds so far: the clock of run deadlines."""
    return time.monotonic() + _offset


def perf_counter() -> float:
    """`time.perf_counter()` plus the virtual seconds so far: the clock of durations."""
    return time.perf_counter() + _offset


def advance(seconds: float) -> None:
    """Let `seconds` pass at once (a simulated answer's latency that nobody waited); negative values add nothing."""
    global _offset
    if seconds > 0:
        with _lock:
            _offset += seconds


def virtual_seconds() -> float:
    """The seconds `advance` has added in this process."""
    return _offset
