"""INCREMENTAL: evaluate streams for real, breadth-first by complexity, and plan over the real facts only."""

from __future__ import annotations

import heapq
import itertools
import math

from llmtamp.algorithms.bindings import finish
from llmtamp.algorithms.levels import ActiveSet
from llmtamp.algorithms.run_state import Candidate, RunState
from llmtamp.algorithms.stream_plan import (
    PlanNotSupported,
    StreamPlan,
    extract_stream_plan,
)
from llmtamp.errors import PlanningError


def solve_incremental(state: RunState, max_complexity: float = math.inf, success_cost: float = math.inf) -> Candidate | None:
    queue: list = []
    tie = itertools.count()
    limit = 0
    best: Candidate | None = None

    def take_new() -> None:
        for inst in state.facts.instantiator.pop_pending(math.inf):
            if inst.stream.kind in ("function", "rule"):
                continue
            heapq.heappush(queue, (inst.creation_complexity, next(tie), inst))

    while limit <= max_complexity:
        state.clock.check()
        state.stats.iterations += 1
        state.stats.complexity = limit
        state.facts.release(limit)
        take_new()
        while queue and queue[0][0] <= limit:
            c, _, inst = heapq.heappop(queue)
            state.facts.call(inst)
            take_new()
            if not inst.enumerated:
                heapq.heappush(queue, (c + 1, next(tie), inst))
        result = state.plan(state.real_problem())
        if result.outcome == "error":
            raise PlanningError(f"task planner failed: {result.message}")
        if result.solved and _negated_tests_fail(state, result.solution()):
            continue  # their failures are facts now: re-plan on the same facts
        if result.solved:
            cand = finish(state, StreamPlan([], result.solution(), {}), {})
            if cand is not None:
                if best is None or cand.cost < best.cost:
                    best = cand
                if best.cost <= success_cost:
                    return best
        if not queue and not state.facts.deferred:
            return best  # every instance enumerated: the real facts are all there will be
        # the next complexity anything is pending at (one of the two is non-empty, or the loop returned above)
        limit = max(limit + 1, min(pending[0][0] for pending in (queue, state.facts.deferred) if pending))
    return best


def _negated_tests_fail(state: RunState, plan: list[tuple[str, tuple[str, ...]]]) -> bool:
    """Run the negated tests the plan assumes to pass (the planner treats an untested one as passed)."""
    active = ActiveSet(math.inf, dict(state.facts.evaluations), {})
    try:
        steps = extract_stream_plan(state, plan, active).steps
    except PlanNotSupported:
        return False  # validation in `finish` reports it
    failed = False
    for step in steps:
        inst = state.facts.instance_for(step, {})
        if not inst.num_calls:
            state.facts.call(inst)
        failed = failed or not inst.successes
    return failed
