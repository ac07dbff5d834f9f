"""Task planners behind one protocol (`TaskPlanner`): Fast Downward here; the LLM planner in llm_planners."""

from llmtamp.planners.base import PLANNER_OUTCOMES, PlanResult, TaskPlanner
from llmtamp.planners.fast_downward import DEFAULT_SEARCH, FastDownwardPlanner

__all__ = ["PLANNER_OUTCOMES", "PlanResult", "TaskPlanner", "DEFAULT_SEARCH", "FastDownwardPlanner"]
