"""`solve(max_time=...)` holds against user stream code that blocks or loops: a generator, test, function or cost
function still running at the deadline is interrupted (streams/deadline.py), and the solve ends as a timeout.
Before, each of these held `solve(max_time=3)` for the whole 30 s of the call."""

from __future__ import annotations

import dataclasses
import signal
import time

import pytest

from llmtamp import solve
from llmtamp.examples import pick_place_1d
from llmtamp.streams import from_fn, from_gen_fn, from_test
from llmtamp.streams.deadline import Overrun, call_user, minding_deadline, user_code_deadline

BASE = pick_place_1d.make_problem(2)
STUCK_S = 30.0


def _sleep_gen(*args):
    time.sleep(STUCK_S)
    yield None


def _busy_gen(*args):
    """Allocates and drops memory in a pure-Python loop for STUCK_S (the 'memory-hogging generator')."""
    t0, chunks = time.perf_counter(), []
    while time.perf_counter() - t0 < STUCK_S:
        chunks.append(bytearray(10_000))
        if len(chunks) > 5_000:
            chunks.clear()
    yield None


def _sleep_swallowing(*args):
    """User code that catches Exception around its blocking call."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < STUCK_S:
        try:
            time.sleep(STUCK_S)
        except Exception:  # noqa: BLE001 - on purpose: Overrun is no Exception
            pass
    return (0.0,)


def _sleep_value(*args):
    time.sleep(STUCK_S)
    return 1.0


def _sleep_test(*args):
    time.sleep(STUCK_S)
    return True


CASES = {
    "generator": ("sample-region", from_gen_fn(_sleep_gen)),
    "busy generator": ("sample-region", from_gen_fn(_busy_gen)),
    "test": ("test-cfree", from_test(_sleep_test)),
    "function": ("inverse-kinematics", from_fn(_sleep_swallowing)),
    "cost function": ("distance", _sleep_value),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("algorithm", ["adaptive", "bilevel"])
def test_a_stream_call_that_blocks_ends_at_max_time(case, algorithm):
    stream, fn = CASES[case]
    problem = dataclasses.replace(BASE, stream_map={**BASE.stream_map, stream: fn})
    handler, (timer, _) = signal.getsignal(signal.SIGALRM), signal.getitimer(signal.ITIMER_REAL)  # pytest-timeout's
    t0 = time.perf_counter()
    s = solve(problem, algorithm=algorithm, max_time=3, stream_info=pick_place_1d.STREAM_INFO)
    took = time.perf_counter() - t0
    assert s.reason == "timeout" and s.plan is None
    assert took < STUCK_S - 10, took  # the bug took the full 30 s (and more); here ~3 s
    assert signal.getsignal(signal.SIGALRM) is handler  # given back, with the time it had left
    assert (signal.getitimer(signal.ITIMER_REAL)[0] > 0) == (timer > 0)


def test_the_programs_own_alarm_is_kept_and_a_normal_solve_is_unchanged():
    fired = []
    handler = lambda signum, frame: fired.append(signum)  # noqa: E731
    previous, previous_timer = signal.signal(signal.SIGALRM, handler), signal.getitimer(signal.ITIMER_REAL)
    try:
        signal.setitimer(signal.ITIMER_REAL, 600.0)
        s = solve(BASE, algorithm="adaptive", max_time=60, stream_info=pick_place_1d.STREAM_INFO)
        assert s.solved
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert signal.getsignal(signal.SIGALRM) is handler and 500 < left <= 600 and not fired
        signal.setitimer(signal.ITIMER_REAL, 0.2)  # an alarm before our deadline: it is the program's, untouched
        with user_code_deadline(5):
            assert call_user(time.sleep, 0.5) is None and fired == [signal.SIGALRM]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if previous_timer[0]:
            signal.setitimer(signal.ITIMER_REAL, *previous_timer)


def test_call_user_is_interrupted_at_the_deadline_and_returns_values_before_it():
    assert call_user(divmod, 7, 2) == (3, 1)  # outside a solve: a plain call
    with user_code_deadline(5):
        assert call_user(divmod, 7, 2) == (3, 1)
        with pytest.raises(ZeroDivisionError):  # the user's own errors pass through unchanged
            call_user(divmod, 1, 0)
    t0 = time.perf_counter()
    with user_code_deadline(0.5):
        time.sleep(1.0)  # engine code past the deadline: left alone
        with pytest.raises(Overrun):
            call_user(time.sleep, STUCK_S)
    assert time.perf_counter() - t0 < STUCK_S - 10


def test_a_stream_that_keeps_the_deadline_itself_runs_as_engine_code():
    """An LLM sampler's step (minding_deadline) is not interrupted past the deadline: it ends on its own, and the
    alarm that repeats after the deadline cannot land in its clean-up or in a finalizer."""
    finished = []

    def patient_gen(*args):
        time.sleep(6.0)  # past the solve's deadline: a provider call that ends by itself
        finished.append(True)
        yield None

    wrapped = from_gen_fn(patient_gen)
    fn = dataclasses.replace(wrapped, make=minding_deadline(wrapped.make))
    problem = dataclasses.replace(BASE, stream_map={**BASE.stream_map, "sample-region": fn})
    s = solve(problem, algorithm="adaptive", max_time=5, stream_info=pick_place_1d.STREAM_INFO)
    assert s.reason == "timeout" and finished == [True]
    with user_code_deadline(0.2):  # the same generator without the wrapper is interrupted
        with pytest.raises(Overrun):
            call_user(next, wrapped.make())
    assert finished == [True]
