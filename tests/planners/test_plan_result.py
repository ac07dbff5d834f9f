"""PlanResult.solution: the plan of a solved call, and a clear error for a planner that claims one it lacks."""

from __future__ import annotations

import pytest

from llmtamp.errors import PlanningError
from llmtamp.planners.base import PlanResult


def test_solution_of_a_solved_call_is_its_plan():
    plan = [("move", ("a", "b"))]
    assert PlanResult("solved", plan).solution() is plan
    assert PlanResult("solved", []).solution() == []  # the empty plan of a goal that already holds


@pytest.mark.parametrize("result", [PlanResult("solved"), PlanResult("failed", [("move", ("a", "b"))])])
def test_solution_without_a_solved_plan_is_a_planning_error(result):
    with pytest.raises(PlanningError, match="gave no plan"):
        result.solution()
