"""The algorithms by name, each with the EngineSettings fields it reads: one line per algorithm (as pyperplan's
SEARCHES table), so which setting reaches which algorithm is read here and checked by mypy, not looked up by
string. Every algorithm also honours, through the RunState, unit_costs and retract_stale, and the focused family
unit_efforts, max_effort, effort_weight and optimistic_objects (a plan on shared objects is refined, then
planned again)."""

from __future__ import annotations

from typing import Callable

from llmtamp.algorithms.adaptive import solve_adaptive
from llmtamp.algorithms.bilevel import solve_bilevel
from llmtamp.algorithms.focused import solve_focused
from llmtamp.algorithms.incremental import solve_incremental
from llmtamp.algorithms.run_state import Candidate, RunState
from llmtamp.settings.engine import EngineSettings
from llmtamp.vocabulary import Base

Runner = Callable[[RunState, EngineSettings], "Candidate | None"]

RUNNERS: dict[Base, Runner] = {
    Base.ADAPTIVE: lambda state, e: solve_adaptive(
        state, search_sample_ratio=e.search_sample_ratio, balance=e.balance, results_per_visit=e.results_per_visit,
        stream_order=e.stream_order, initial_complexity=e.initial_complexity, max_complexity=e.max_complexity,
        success_cost=e.success_cost, reachieve=e.reachieve,
        complexity_pass=e.complexity_pass, give_up=e.give_up, replan_actions=e.replan_actions,
        binding_priority=e.binding_priority),
    Base.BILEVEL: lambda state, e: solve_bilevel(
        state, max_step_calls=e.max_step_calls, stream_order=e.stream_order, initial_complexity=e.initial_complexity,
        success_cost=e.success_cost, reenable_disabled=e.reenable_disabled),
    Base.FOCUSED: lambda state, e: solve_focused(
        state, stream_order=e.stream_order, max_complexity=e.max_complexity, success_cost=e.success_cost,
        replan_actions=e.replan_actions),
    Base.INCREMENTAL: lambda state, e: solve_incremental(
        state, max_complexity=e.max_complexity, success_cost=e.success_cost),
}

__all__ = ["RUNNERS", "Runner"]
