"""Text describing why an optimistic plan could not be refined, for planners that learn from it (LLMs)."""

from __future__ import annotations

from llmtamp.algorithms.run_state import RunState
from llmtamp.algorithms.stream_plan import StreamPlan


def refinement_failure(state: RunState, plan: StreamPlan, failed_index: int) -> str:
    """Which stream failed, on which inputs, and for which action of the plan."""
    step = plan.steps[failed_index]
    free = [a for a in step.inputs + step.outputs if state.table.is_optimistic(a)]
    uses = sorted({plan.first_use[a] for a in free if a in plan.first_use})
    if uses:
        name, args = plan.action_plan[uses[0]]
        where = f" needed by step {uses[0] + 1} ({name} {' '.join(args)})"
    else:
        where = ""
    kind = "test" if not step.stream.outputs else "stream"
    return (
        f"The plan could not be refined: {kind} {step.stream.name}({' '.join(step.inputs)}) found no valid "
        f"values{where}."
    )


def tell_planner(state: RunState, text: str) -> None:
    state.planner.feedback(text)
    state.events.emit("feedback", text=text)
