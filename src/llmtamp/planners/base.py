"""The task-planner protocol: anything that turns a PDDL domain + problem into a plan or a classified failure."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

from llmtamp.pddl.model import Domain, Problem

PLANNER_OUTCOMES = ("solved", "unsolvable", "timeout", "out_of_memory", "error")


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

    @property
    def solved(self) -> bool:
        return self.outcome == "solved"


class TaskPlanner(Protocol):
    def solve(self, domain: Domain, problem: Problem, time_limit: float, max_cost: float = math.inf) -> PlanResult:
        """Plan for `problem`; never raises for planning failures (they are outcomes)."""
        ...
