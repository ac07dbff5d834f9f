"""Our PDDLStream-style example problems, each solved by every algorithm and its plan replayed independently
with the example's own semantics (not the engine's compiled domain)."""

from __future__ import annotations

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import ALGORITHMS
from llmtamp.examples import courier_fluent, planar_tamp, relay_derived, scan_exogenous, shelf_fluent


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("n", [1, 3])
def test_fluent_test_sees_the_state_of_each_pick(algorithm, n):
    problem = shelf_fluent.make_problem(n)
    s = solve(problem, algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    shelf_fluent.check_plan(problem, s.plan)
    assert [a for a, _ in s.plan].count("stow") == n - 1  # every block in front is stowed first


def test_fluent_test_gets_the_fluent_facts_of_the_state():
    problem = shelf_fluent.make_problem(2)
    seen = []
    original = problem.stream_map["test-reachable"].fn

    def spy(block, fluents=()):
        seen.append((block, sorted(fluents)))
        return original(block, fluents=fluents)

    problem.stream_map["test-reachable"] = type(problem.stream_map["test-reachable"])(
        lambda b, fluents=(): iter([[()] if spy(b, fluents=fluents) else []]), "test", spy)
    s = solve(problem, algorithm="adaptive", max_time=60)
    assert s.solved
    assert ("b1", [("atpose", "b0", 1.0), ("atpose", "b1", 2.0)]) in seen  # first try: b0 still in front
    assert ("b1", [("atpose", "b1", 2.0)]) in seen  # after b0 was stowed


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_fluent_stream_plans_each_drive_in_its_own_state(algorithm):
    calls: list[tuple] = []
    problem = courier_fluent.make_problem(calls)
    s = solve(problem, algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    courier_fluent.check_plan(problem, s.plan)  # each drive's route is the one planned for its state
    # one optimistic route s0 -> s1 stood for two drives: the route planner was asked in both states
    assert ("s0", "s1", (("c", "s1"),)) in calls and ("s0", "s1", (("c", "s0"),)) in calls


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_fluent_stream_failing_in_a_state_is_avoided_in_that_state(algorithm):
    calls: list[tuple] = []
    problem = courier_fluent.make_problem(calls, junction=True)
    s = solve(problem, algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    courier_fluent.check_plan(problem, s.plan, junction=True)
    assert ("s0", "s1", (("c", "s1"), ("d", "s2"))) in calls  # the first plan's drive, refused with d at s2
    assert s.plan[:2] == [("drive", ("s0", "s2", ("route", "s0", "s2", (("c", "s1"), ("d", "s2"))))),
                          ("load", ("d", "s2"))]  # so the junction is cleared first


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_exogenous_stream_facts_hold_only_after_the_scan(algorithm):
    problem = scan_exogenous.make_problem(2)
    s = solve(problem, algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    scan_exogenous.check_plan(problem, s.plan)


_SLOW = {("pack", "focused"), ("pack", "incremental")}


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("variant", planar_tamp.VARIANTS)
def test_planar_pick_and_place_in_every_variant(variant, algorithm, request):
    if (variant, algorithm) in _SLOW:
        request.applymarker(pytest.mark.slow)
    problem = planar_tamp.make_problem(variant)
    s = solve(problem, algorithm=algorithm, max_time=120, stream_info=planar_tamp.STREAM_INFO)
    assert s.solved, s.reason
    assert planar_tamp.check_plan(problem, s.plan) == pytest.approx(s.cost)
    if variant in ("blocked", "tight"):
        steps = [(n, a[0]) for n, a in s.plan]
        last_place_a = max(i for i, st in enumerate(steps) if st == ("place", "a"))
        assert steps.index(("pick", "b")) < last_place_a  # the blocker leaves the region before a enters


def test_planar_replay_catches_a_collision():
    """The independent check can fail: b placed back onto the region a now occupies."""
    problem = planar_tamp.make_problem("blocked")
    s = solve(problem, algorithm="bilevel", max_time=60, stream_info=planar_tamp.STREAM_INFO)
    plan = list(s.plan)
    place_a = max(i for i, (n, a) in enumerate(plan) if n == "place" and a[0] == "a")
    pose_a = plan[place_a][1][1]
    b_place = next(i for i, (n, a) in enumerate(plan) if n == "place" and a[0] == "b")
    name, (b, p, g, q) = plan[b_place]
    plan[b_place] = (name, (b, pose_a, g, q))
    with pytest.raises(AssertionError):
        planar_tamp.check_plan(problem, plan)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_relays_bridge_the_gap_through_a_recursive_derived_predicate(algorithm):
    problem = relay_derived.make_problem()
    s = solve(problem, algorithm=algorithm, max_time=120, stream_info=relay_derived.STREAM_INFO)
    assert s.solved, s.reason
    relay_derived.check_plan(problem, s.plan)
    assert len(s.plan) >= 2  # range 2 over a gap of 5: one relay cannot do it
