"""Warm Fast Downward planners for `solve()` calls that bring no planner of their own.

Starting a planner's translator process costs ~0.3-0.5 s on this machine (a Python start and Fast Downward's
translator imports), more than a small problem's whole search: PDDLStream pays no such cost, as it translates
in-process. So a solve borrows an idle planner and gives it back afterwards; at most `MAX_IDLE` wait, per
process. A planner holds no run data (every call gets its own temp dir). A forked child forgets the parent's
planners without closing them (their processes belong to the parent).
"""

from __future__ import annotations

import atexit
import os
import threading

from llmtamp.planners.fast_downward import FastDownwardPlanner

MAX_IDLE = 2
_idle: list[FastDownwardPlanner] = []
_lock = threading.Lock()


def borrow() -> FastDownwardPlanner:
    with _lock:
        if _idle:
            return _idle.pop()
    return FastDownwardPlanner()


def give_back(planner: FastDownwardPlanner) -> None:
    with _lock:
        if len(_idle) < MAX_IDLE:
            _idle.append(planner)
            return
    planner.close()


def close_idle() -> None:
    """Shut the idle planners' processes (also run at interpreter exit)."""
    with _lock:
        planners, _idle[:] = list(_idle), []
    for p in planners:
        p.close()


def _forget_in_child() -> None:
    global _lock
    _idle.clear()
    _lock = threading.Lock()


atexit.register(close_idle)
os.register_at_fork(after_in_child=_forget_in_child)
