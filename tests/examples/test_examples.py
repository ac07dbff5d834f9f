"""Our PDDLStream-style example problems, each solved by every algorithm and its plan replayed independently
with the example's own semantics (not the engine's compiled domain)."""

from __future__ import annotations

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import ALGORITHMS
from llmtamp.examples import scan_exogenous, shelf_fluent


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
def test_exogenous_stream_facts_hold_only_after_the_scan(algorithm):
    problem = scan_exogenous.make_problem(2)
    s = solve(problem, algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    scan_exogenous.check_plan(problem, s.plan)
