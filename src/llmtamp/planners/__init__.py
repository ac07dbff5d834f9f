"""Task planners behind one protocol (`TaskPlanner`): Fast Downward here; the LLM planner in llm_planners."""

from typing import Any

__all__ = ["PLANNER_OUTCOMES", "PlanResult", "TaskPlanner", "DEFAULT_SEARCH", "FastDownwardPlanner", "PlannerPool"]


def __getattr__(name: str) -> Any:
    # Lazy, so that importing llmtamp.planners.translator (to start FD's translator first) imports no PDDL code.
    if name in ("PLANNER_OUTCOMES", "PlanResult", "TaskPlanner"):
        from llmtamp.planners import base

        return getattr(base, name)
    if name in ("DEFAULT_SEARCH", "FastDownwardPlanner"):
        from llmtamp.planners import fast_downward

        return getattr(fast_downward, name)
    if name == "PlannerPool":
        from llmtamp.planners.pool import PlannerPool

        return PlannerPool
    raise AttributeError(name)
