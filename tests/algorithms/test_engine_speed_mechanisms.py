"""The mechanisms behind the engine's speed, checked by their effects (no timings): deferred joining of deep
samples and on-demand cost functions (the warm planner pool: tests/planners/test_pool.py)."""

from __future__ import annotations

import pytest

from llmtamp import solve
from llmtamp.algorithms.run_state import RunState
from llmtamp.examples import planar_tamp, relay_derived, shelf_fluent
from llmtamp.planners import FastDownwardPlanner


def _pair_instances(state: RunState) -> int:
    return sum(1 for (name, _) in state.facts.instantiator.instances if name == "test-in-range")


def test_deep_samples_are_joined_only_when_the_limit_reaches_them():
    state = RunState(relay_derived.make_problem(), planner=FastDownwardPlanner(), stream_info=relay_derived.STREAM_INFO)
    try:
        before = _pair_instances(state)  # base and target only
        sampler = state.facts.instance(state.task.streams["sample-site"], ("r0",))
        for _ in range(6):
            state.facts.call(sampler)  # sites at complexity 1..6
        sites = {f: r.complexity for r in sampler.all_results() for f in r.certified()}
        assert sorted(sites.values()) == [1, 2, 3, 4, 5, 6]
        assert _pair_instances(state) == before and not set(sites) & set(state.facts.instantiator.facts)
        state.facts.release(3)
        assert _pair_instances(state) > before
        assert {f for f in sites if f in state.facts.instantiator.facts} == {f for f, c in sites.items() if c <= 3}
        joined = _pair_instances(state)
        state.facts.release(10)
        assert set(sites) <= set(state.facts.instantiator.facts) and _pair_instances(state) > joined
    finally:
        state.planner.close()


def test_bound_plans_get_the_costs_of_deferred_samples():
    """Planar pack binds deep pose samples; their motion costs must still be real values in the plan's cost."""
    problem = planar_tamp.make_problem("pack")
    s = solve(problem, algorithm="adaptive", max_time=120, stream_info=planar_tamp.STREAM_INFO)
    assert s.solved and planar_tamp.check_plan(problem, s.plan) == pytest.approx(s.cost)


def test_results_per_visit_is_a_checked_setting():
    from llmtamp.errors import ConfigError

    with pytest.raises(ConfigError, match="results_per_visit"):
        solve(shelf_fluent.make_problem(1), algorithm="adaptive", max_time=10, results_per_visit=-1)
    for r in (0, 1, 3):  # 0: all results at once, as before
        assert solve(shelf_fluent.make_problem(2), algorithm="adaptive", max_time=60, results_per_visit=r).solved
