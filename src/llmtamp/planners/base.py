"""The task-planner protocol: anything that turns a PDDL domain + problem into a plan or a classified failure."""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar

from llmtamp.errors import PlanningError
from llmtamp.pddl.model import Domain, Problem

# "unsolvable" is a proof (no plan exists); "failed" only says this call found none (an LLM planner under the
# paper's protocol), so an algorithm raises its complexity limit and plans again instead of giving up.
PLANNER_OUTCOMES = ("solved", "unsolvable", "failed", "timeout", "out_of_memory", "error")


@dataclass
class PlanResult:
    outcome: str
    plan: list[tuple[str, tuple[str, ...]]] | None = None
    cost: float | None = None
    time_s: float = 0.0
    message: str = ""
    translate_s: float = 0.0
    search_s: float = 0.0
    ground_actions: list[str] = field(default_factory=list)  # filled when requested
    # a "failed" call that still ends the run once the optimistic space is exhausted and nothing is queued (the
    # reference's LLM failure: PDDLStream turns FAILED into INFEASIBLE when no stream instance is left to add)
    final_when_exhausted: bool = False

    @property
    def solved(self) -> bool:
        return self.outcome == "solved"

    def solution(self) -> list[tuple[str, tuple[str, ...]]]:
        """The plan of a solved call; a planner that reports "solved" without a plan is a planner bug."""
        if not self.solved or self.plan is None:
            raise PlanningError(f"task planner gave no plan (outcome {self.outcome!r})")
        return self.plan

    @property
    def proves_unsolvable(self) -> bool:
        """False for a "failed" call: it proves nothing, so it must never end a run by itself (unless
        `final_when_exhausted`: the algorithms ask this only once nothing is pending beyond the limit)."""
        return self.outcome != "failed" or self.final_when_exhausted


# what the engine may charge each ground action beside the domain's costs: (action name, args) -> cost
ActionCosts = Callable[[str, tuple[str, ...]], float]


class TaskPlanner(abc.ABC):
    """Every hook the engine calls on a planner; all but `solve` default to doing nothing.

    `attach(state)` comes once before the first call, with the run's RunState (object table, optimistic
    origins, stream instances: LLM planners describe values with it); `feedback(text)` after each failed
    refinement, in words (feedback.py); `close()` when the run ends (the engine closes only planners it made).
    A planner whose `takes_action_costs` is true accepts the keyword `action_costs` (an ActionCosts) in
    `solve`: the engine then passes the stream efforts of the optimistic task's actions (algorithms/effort.py).
    """

    takes_action_costs: ClassVar[bool] = False

    @abc.abstractmethod
    def solve(self, domain: Domain, problem: Problem, time_limit: float, max_cost: float = math.inf) -> PlanResult:
        """Plan for `problem`; never raises for planning failures (they are outcomes)."""

    def attach(self, state: Any) -> None:  # noqa: B027 - optional hook, no-op by default
        """See the class docstring (the RunState is typed Any: planners/ does not import the engine)."""

    def feedback(self, text: str) -> None:  # noqa: B027
        """See the class docstring."""

    def close(self) -> None:  # noqa: B027
        """See the class docstring."""
