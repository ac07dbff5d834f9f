"""`PlannerPool`: warm Fast Downward planners that the caller owns and closes, lent to `solve()` calls.

Starting a planner's translator process costs ~0.3-0.5 s on this machine (a Python start and Fast Downward's
translator imports), more than a small problem's whole search; PDDLStream pays no such cost, as it translates
in-process. A `solve(..., planners=pool)` borrows an idle planner and gives it back afterwards, so repeated
solves in one process pay that start once. The pool is an object, not process state (DESIGN.md: no module-level
registries): two pools share nothing, and `close()` (or leaving its `with` block) stops its planners' processes.
A planner holds no run data (every call gets its own temp dir), so lending it to the next solve is safe.
"""

from __future__ import annotations

import contextlib
import os
import threading
from typing import Iterator

from llmtamp.errors import PlanningError
from llmtamp.planners.fast_downward import FastDownwardPlanner

MAX_IDLE = 2  # idle planners kept: one per solve that runs at the same time, for a thread or two


class PlannerPool:
    """Idle warm planners, at most `max_idle`; thread-safe, each borrower gets a planner of its own.

    A forked child does not use the planners it inherited (their processes belong to the parent): it forgets them
    and starts its own. A pool left unclosed is not a leak at exit: a translator ends when its pipe from this
    process closes, but close the pool to stop the processes when you are done with it.
    """

    def __init__(self, max_idle: int = MAX_IDLE):
        if max_idle < 0:
            raise PlanningError(f"max_idle must be a non-negative integer, got {max_idle}")
        self.max_idle = max_idle
        self._idle: list[FastDownwardPlanner] = []
        self._lock = threading.Lock()
        self._pid = os.getpid()
        self.closed = False

    def borrow(self) -> FastDownwardPlanner:
        """An idle planner, or a new one; give it back with `give_back` (or `discard` it)."""
        with self._lock:
            self._forget_if_forked()
            if self.closed:
                raise PlanningError("the PlannerPool is closed")
            if self._idle:
                return self._idle.pop()
        return FastDownwardPlanner()

    def give_back(self, planner: FastDownwardPlanner) -> None:
        """Keep `planner` for the next borrower; it is closed instead when the pool is closed or full."""
        with self._lock:
            self._forget_if_forked()
            if not self.closed and len(self._idle) < self.max_idle:
                self._idle.append(planner)
                return
        planner.close()

    @contextlib.contextmanager
    def lend(self) -> Iterator[FastDownwardPlanner]:
        """A borrowed planner for the block: given back when the block ends normally, closed when it raises
        (interrupted, perhaps mid-call, its state is unknown, so it is not lent again)."""
        planner = self.borrow()
        try:
            yield planner
        except BaseException:
            planner.close()
            raise
        self.give_back(planner)

    @property
    def translator_pids(self) -> list[int]:
        """The running translator processes of the idle planners."""
        with self._lock:
            self._forget_if_forked()
            return [pid for pid in (p.translator_pid for p in self._idle) if pid is not None]

    def close(self) -> None:
        """Stop the idle planners' processes; planners still lent out are closed when given back. Idempotent."""
        with self._lock:
            self._forget_if_forked()
            self.closed = True
            planners, self._idle = self._idle, []
        for p in planners:
            p.close()

    def __enter__(self) -> PlannerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _forget_if_forked(self) -> None:
        if os.getpid() != self._pid:  # the lock is held: it is this process's copy
            self._idle = []
            self._pid = os.getpid()
