"""User stream code under the solve's deadline: inside `user_code_deadline(max_time)` (entered by `solve`), a
call made through `call_user(fn, *args)` that is still running when the time is up is interrupted.

The engine checks the clock between stream calls, so one call that blocks (a sampler that sleeps, waits on a
socket or loops for minutes) used to hold `solve(max_time=5)` for as long as it liked. Here the solve runs
under an interval timer (SIGALRM) armed once for its deadline; at the deadline, and every REPEAT_S after it,
the handler raises `Overrun` if user code is running (engine code is left alone: it checks the clock itself),
and the engine turns that into its own deadline: the solve ends as a timeout. `Overrun` is a BaseException,
so user code that catches `Exception` does not swallow it. A call costs two attribute stores; the timer is set
once per solve.

What Python cannot interrupt: a long call into C that does not return to the interpreter (a numpy operation
on a huge array, a C extension's busy loop) ends only when that call returns; code that catches
BaseException (a bare `except:`) and goes on is interrupted again every REPEAT_S; a generator interrupted
this way is closed (the solve is over anyway). Blocking system calls (sleep, socket reads, lock waits) are
interrupted. A solve running in another thread than the main one runs without the timer (Python delivers
signals to the main thread only), and so does one whose deadline is later than an alarm the program itself
has armed (its alarm comes first and is left alone). The program's own SIGALRM handler and timer are given
back when the solve ends, the time left on the timer shortened by the solve. A stream that keeps the deadline
itself (`minding_deadline`: the LLM samplers) runs as engine code.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from typing import Any, Callable, Iterator

REPEAT_S = 0.01  # after the deadline, the handler fires again this often
LONGEST_S = 30 * 24 * 3600.0  # a limit longer than this is no limit (and would overflow the timer)


class Overrun(BaseException):
    """Raised inside user code that is still running at the solve's deadline."""


class _Clock:
    """One solve under the timer; `inside` while a user call runs."""

    inside = False


_clocks: list[_Clock] = []  # the solves under the timer, innermost last (a stream may itself call solve)


def _on_alarm(signum: int, frame: Any) -> None:
    if _clocks and _clocks[-1].inside:
        raise Overrun()


def call_user(fn: Callable[..., Any], *args: Any) -> Any:
    """`fn(*args)`, interrupted with Overrun at the deadline of the solve it runs in (if under the timer)."""
    if not _clocks:
        return fn(*args)
    clock = _clocks[-1]
    clock.inside = True
    try:
        return fn(*args)
    finally:
        clock.inside = False


def minding_deadline(make: Callable[..., Iterator[Any]]) -> Callable[..., Iterator[Any]]:
    """`make` for a stream whose own code keeps the run's deadline (an LLM sampler: its provider call ends at the
    deadline by itself, and a local model's native call could not be interrupted anyway): each step of its
    iterator runs as engine code, so the repeating alarm never lands in its clean-up or in a finalizer that clean-up
    sets off (Python can only print an exception raised there as 'ignored')."""

    def steps(*args: Any, **kwargs: Any) -> Iterator[Any]:
        inner = make(*args, **kwargs)
        while True:
            clock = _clocks[-1] if _clocks else None
            was = clock.inside if clock else False
            if clock:
                clock.inside = False
            try:
                item = next(inner)
            except StopIteration:
                return
            finally:
                if clock:
                    clock.inside = was
            yield item

    return steps


@contextlib.contextmanager
def user_code_deadline(max_time: float) -> Iterator[None]:
    """Put the calls made through `call_user` in this block under a timer that ends them after `max_time` s."""
    if not (0 < max_time < LONGEST_S) or threading.current_thread() is not threading.main_thread():
        yield
        return
    t0 = time.perf_counter()
    their_left, their_interval = signal.getitimer(signal.ITIMER_REAL)
    if their_left and their_left <= max_time:
        yield  # the program's own alarm comes first: leave it alone
        return
    their_handler = signal.signal(signal.SIGALRM, _on_alarm)
    clock = _Clock()
    _clocks.append(clock)
    try:
        signal.setitimer(signal.ITIMER_REAL, max_time, REPEAT_S)
        yield
    finally:
        while True:  # an alarm can land in the clean-up too (an outer solve's): it is done again until complete
            try:
                _restore(clock, their_handler, their_left, their_interval, t0)
                break
            except Overrun:
                continue


def _restore(clock: _Clock, handler: Any, left: float, interval: float, t0: float) -> None:
    signal.setitimer(signal.ITIMER_REAL, 0)
    if clock in _clocks:
        _clocks.remove(clock)
    signal.signal(signal.SIGALRM, signal.SIG_DFL if handler is None else handler)  # None: set outside Python
    if left:
        signal.setitimer(signal.ITIMER_REAL, max(left - (time.perf_counter() - t0), 1e-6), interval)
