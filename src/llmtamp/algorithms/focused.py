"""FOCUSED: plan optimistically, bind the stream plan in one pass, re-plan.

Unlike the reference (which stored real samples at infinite complexity, so later plans never saw them), real
facts keep their true complexity, so samples drawn in earlier iterations are reused. Called instances stop
offering optimistic outputs until the complexity limit rises, when they are re-enabled.
"""

from __future__ import annotations

import math
from collections.abc import Collection

from llmtamp.algorithms.bindings import finish
from llmtamp.algorithms.defer import check_replan_actions, defer_results
from llmtamp.algorithms.instances import StreamInstance
from llmtamp.algorithms.feedback import refinement_failure, tell_planner
from llmtamp.algorithms.levels import active_set, pending_beyond
from llmtamp.algorithms.run_state import Candidate, RunState
from llmtamp.algorithms.optimizers import combine_optimizers
from llmtamp.algorithms.stream_plan import PlanNotSupported, extract_stream_plan, order_stream_plan
from llmtamp.errors import PlanningError


def solve_focused(state: RunState, stream_order: str = "fail_first", max_complexity: float = math.inf,
                  success_cost: float = math.inf, replan_actions: Collection[str] = ()) -> Candidate | None:
    replan = check_replan_actions(state, replan_actions)
    limit = 0
    disabled: list[StreamInstance] = []
    best: Candidate | None = None
    while limit <= max_complexity:
        state.clock.check()
        state.stats.iterations += 1
        state.stats.complexity = limit
        state.facts.expand(limit)
        active = active_set(state.facts, limit)
        result = state.plan(state.build_problem(active.complexity), active=active)
        if result.outcome == "error":
            raise PlanningError(f"task planner failed: {result.message}")
        if not result.solved:
            if not pending_beyond(state.facts, limit) and not disabled:
                return best
            limit += 1
            for inst in disabled:
                inst.disabled = False
            disabled.clear()
            continue
        try:
            sp = extract_stream_plan(state, result.solution(), active)
        except PlanNotSupported as exc:
            tell_planner(state, f"The plan is not executable: {exc}")
            limit += 1
            continue
        if state.facts.levels.refine(sp.steps, limit):
            continue  # the plan rested on shared objects: re-plan on the refined instances
        defer_results(state, sp, replan)
        sp.steps = order_stream_plan(combine_optimizers(state, sp.steps, sp.action_plan), state.task.info, stream_order)
        mapping: dict[str, str] = {}
        failed = None
        for i, step in enumerate(sp.steps):
            inst = state.facts.instance_for(step, mapping)
            previous = inst.all_results()
            new = state.facts.call(inst) if not inst.enumerated else []
            if inst not in disabled:
                inst.disabled = True
                disabled.append(inst)
            results = new or previous
            if not results:
                failed = i
                break
            mapping.update(zip(step.outputs, results[-1].outputs))
        if failed is None:
            cand = finish(state, sp, mapping)
            if cand is not None:
                if best is None or cand.cost < best.cost:
                    best = cand
                if best.cost <= success_cost:
                    return best
        else:
            tell_planner(state, refinement_failure(state, sp, failed))
    return best
