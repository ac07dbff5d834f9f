"""PlannerPool: solves given a pool reuse its warm planner processes; closing it stops them; a failed solve leaves
it usable; pools share nothing; a solve or run without a pool leaves no process behind."""

from __future__ import annotations

import os
import time

import pytest

from llmtamp import PlannerPool, RunSpec, execute, solve
from llmtamp.errors import PlanningError
from llmtamp.examples import shelf_fluent


def _solve(pool: PlannerPool | None = None, **kwargs):
    return solve(shelf_fluent.make_problem(1), algorithm="focused", max_time=60, planners=pool, **kwargs)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _children() -> set[int]:
    """This process's live child processes."""
    kids = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == os.getpid() and fields[0] != "Z":
                kids.add(int(entry))
    return kids


def test_solves_given_a_pool_reuse_its_planner_process_and_close_stops_it():
    with PlannerPool() as pool:
        assert _solve(pool).solved
        (pid,) = pool.translator_pids
        assert _alive(pid)
        assert _solve(pool).solved
        assert pool.translator_pids == [pid]  # the second solve used the same translator process
    assert pool.closed and pool.translator_pids == []
    assert not _alive(pid)
    with pytest.raises(PlanningError, match="closed"):
        _solve(pool)


def test_a_planner_given_back_to_a_closed_or_full_pool_is_stopped():
    pool = PlannerPool(max_idle=1)
    a, b = pool.borrow(), pool.borrow()
    assert a is not b  # each borrower gets its own
    for p in (a, b):
        p.start()
    pool.give_back(a)
    pool.give_back(b)  # the pool is full: b is closed
    assert b.translator_pid is None and pool.translator_pids == [a.translator_pid]
    c = pool.borrow()
    assert c is a
    pool.close()
    pool.give_back(c)  # lent out while the pool closed
    assert c.translator_pid is None


def test_a_timed_out_solve_leaves_the_pool_usable():
    with PlannerPool() as pool:
        assert _solve(pool).solved
        s = solve(shelf_fluent.make_problem(3), algorithm="adaptive", max_time=0.001, planners=pool)
        assert s.reason == "timeout"
        assert _solve(pool).solved
        assert len(pool.translator_pids) == 1


def test_a_solve_that_raises_stops_its_planner_and_leaves_the_pool_usable():
    def interrupt(stats):
        raise KeyboardInterrupt

    with PlannerPool() as pool:
        assert _solve(pool).solved
        (pid,) = pool.translator_pids
        with pytest.raises(KeyboardInterrupt):
            _solve(pool, progress=interrupt)
        assert pool.translator_pids == [] and not _alive(pid)  # not lent again after an interruption
        assert _solve(pool).solved


def test_two_pools_share_nothing():
    with PlannerPool() as first, PlannerPool() as second:
        assert _solve(first).solved and _solve(second).solved
        (a,), (b,) = first.translator_pids, second.translator_pids
        assert a != b
        first.close()
        assert not _alive(a) and _alive(b)
        assert _solve(second).solved and second.translator_pids == [b]


def test_a_solve_without_a_pool_leaves_no_process():
    before = _children()
    assert _solve().solved
    assert _children() <= before


def test_a_forked_child_does_not_use_the_parents_planners():
    with PlannerPool() as pool:
        assert _solve(pool).solved
        (pid,) = pool.translator_pids
        child = os.fork()
        if child == 0:  # the child: it forgets the parent's planner (and must not stop it)
            code = 0 if pool.translator_pids == [] and pool.borrow().translator_pid is None else 1
            os._exit(code)
        _, status = os.waitpid(child, 0)
        assert os.waitstatus_to_exitcode(status) == 0
        assert pool.translator_pids == [pid] and _alive(pid)
        assert _solve(pool).solved and pool.translator_pids == [pid]


def test_execute_holds_a_pool_of_its_own_or_uses_the_callers():
    spec = RunSpec("adaptive", "blocked", 0, time_limit_s=60)
    before = _children()
    assert execute(spec).outcome == "solved"
    deadline = time.monotonic() + 5
    while not _children() <= before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _children() <= before
    with PlannerPool() as pool:
        assert execute(spec, planners=pool).outcome == "solved"
        pids = pool.translator_pids
        assert len(pids) == 1
        assert execute(spec, planners=pool).outcome == "solved"
        assert pool.translator_pids == pids
