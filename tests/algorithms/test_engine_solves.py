"""Every algorithm, through the public API, on the project's problems; every plan is re-checked independently."""

from __future__ import annotations

import pytest
from engine_replay import replay, simulate_1d
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from llmtamp import solve
from llmtamp.algorithms.api import ALGORITHMS
from llmtamp.examples import blocksworld, pick_place_1d

GOAL_1D = (6.0, 7.5)  # pick_place_1d's default goal region


def _check_plan(problem, solution):
    assert solution.reason == "solved" and solution.solved, solution.reason
    result = replay(problem, solution)
    assert result.valid, result.message
    assert solution.cost == pytest.approx(result.cost)
    return result


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("n", [2, 3, 4])
def test_1d_pick_place_moves_the_blocker_first(algorithm, n):
    problem = pick_place_1d.make_problem(n)
    s = solve(problem, algorithm=algorithm, max_time=60, seed=0, stream_info=pick_place_1d.STREAM_INFO)
    _check_plan(problem, s)
    simulate_1d(problem, s.plan, GOAL_1D)
    picks = [args[0] for name, args in s.plan if name == "pick"]
    assert picks[0] == "b1" and picks[-1] == "b0"  # the blocker leaves the goal region before b0 can enter
    st_ = s.stats
    assert st_["planner_calls"] >= 2 and st_["iterations"] >= 1 and st_["stream_errors"] == 0
    assert sum(st_["evaluations_by_stream"].values()) == st_["stream_evaluations"] > 0
    assert st_["run_time_s"] >= st_["search_time_s"] >= 0 and st_["sampling_time_s"] >= 0


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("n", [2, 4])
def test_blocksworld_with_stream_facts(algorithm, n):
    problem = blocksworld.make_problem(n)
    s = solve(problem, algorithm=algorithm, max_time=60, seed=0)
    _check_plan(problem, s)
    assert ("unstack", (f"b{n - 1}", f"b{n - 2}")) in s.plan  # the initial (size-illegal) stack must be undone
    evaluated = s.stats["evaluations_by_stream"]
    assert evaluated.get("find-spot", 0) >= 1 and evaluated.get("test-stackable", 0) >= n - 1
    certified = {f[0] for f in s.certificate}
    assert {"stackable", "spot", "placeable"} <= certified  # the static facts came from the streams


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_infeasible_finite_problem_gives_up(algorithm):
    s = solve(blocksworld.make_infeasible(3), algorithm=algorithm, max_time=60, seed=0)
    assert s.plan is None and not s.solved
    assert s.reason == "gave_up"  # not "timeout": the stream space is finite and the engine must notice
    assert s.stats["run_time_s"] < 60
    assert s.stats["planner_calls"] >= 1


def test_incremental_enumerates_the_whole_finite_space_before_giving_up():
    s = solve(blocksworld.make_infeasible(3), algorithm="incremental", max_time=60)
    # 3 blocks: find-spot yields 3 spots per block (+1 call to see it exhausted), stackable on 3*3 ordered pairs
    assert s.stats["evaluations_by_stream"] == {"find-spot": 12, "test-stackable": 9}


@settings(max_examples=6, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(2, 3), seed=st.integers(0, 10_000), goal_lo=st.floats(4.0, 9.0))
def test_property_every_returned_plan_validates(n, seed, goal_lo):
    problem = pick_place_1d.make_problem(n, seed=seed, goal_lo=goal_lo)
    s = solve(problem, algorithm="adaptive", max_time=60, seed=seed, stream_info=pick_place_1d.STREAM_INFO,
              search_sample_ratio=1e-9)  # (nearly) no time-shared sampling: greedy dives and idle sampling only
    _check_plan(problem, s)
    simulate_1d(problem, s.plan, (goal_lo, goal_lo + 1.5))


def test_replay_rejects_a_tampered_plan():
    """The re-check must be able to fail: dropping the blocker's move leaves b0 placed into a collision."""
    problem = pick_place_1d.make_problem(2)
    s = solve(problem, algorithm="focused", max_time=60, stream_info=pick_place_1d.STREAM_INFO)
    _check_plan(problem, s)
    first_b0 = next(i for i, (name, args) in enumerate(s.plan) if name == "pick" and args[0] == "b0")
    s.plan = s.plan[first_b0:]  # the gripper starts at b0's pose, so only the collision can make this fail
    result = replay(problem, s)
    assert not result.valid
