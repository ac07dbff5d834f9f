"""BILEVEL: plan, then a depth-first backtracking search over the stream plan's bindings.

Unlike the reference (which made every instance of any depth optimistic and every real sample visible, so
the optimistic task exploded as samples accumulated), planning uses complexity levels as ADAPTIVE does: the
limit rises only when no plan exists, so samples deep in a generator enter the task only when needed. Each step gets at
most `max_step_calls` calls per assignment of the earlier steps; revisiting a step with the same inputs reuses
earlier samples before drawing new ones. When the search is exhausted, the deepest failing step is diagnosed:
if objects in the initial state caused it, the failed action must wait until they are moved
(failure_constraints); otherwise that step's optimistic instance is retired. Then it re-plans, keeping every
sample and cache. With `reenable_disabled`, the retired instances that can still give samples are enabled again
before the run gives up (as PDDLStream re-enables disabled instances when the complexity rises), and the limit
jumps to where the first of them re-enters the task.
"""

from __future__ import annotations

import math

from llmtamp.algorithms.bindings import finish
from llmtamp.algorithms.failure_constraints import add_failure_constraint
from llmtamp.algorithms.feedback import refinement_failure, tell_planner
from llmtamp.algorithms.instances import StreamInstance
from llmtamp.algorithms.levels import active_set, instance_levels, pending_beyond
from llmtamp.algorithms.run_state import Candidate, RunState
from llmtamp.algorithms.optimizers import combine_optimizers, is_cluster
from llmtamp.algorithms.stream_plan import PlanNotSupported, StreamPlan, extract_stream_plan, order_stream_plan
from llmtamp.errors import PlanningError

MAX_OPTIMISTIC_RESULTS = 200_000  # guards against stream graphs with generator cycles


def backtrack(state: RunState, sp: StreamPlan, max_step_calls: int) -> tuple[Candidate | None, int, dict[str, str]]:
    """Depth-first search over the stream plan's bindings with conflict-directed backjumping.

    A step's results depend only on its inputs, so when a step runs out of values the search jumps back to
    the latest step that produced one of its inputs (or that a later failure was traced to), not merely to
    the previous step: re-sampling independent steps in between cannot help. Returns (candidate, deepest
    failing step, mapping reached there).
    """
    steps = sp.steps
    n = len(steps)
    producer = {o: k for k, s in enumerate(steps) for o in s.outputs}
    producers = [{producer[a] for a in s.needs if a in producer} for s in steps]
    conflicts = [set(p) for p in producers]
    mappings: list[dict[str, str]] = [{} for _ in range(n + 1)]  # an entry is replaced (not changed) on arrival
    used = [0] * n
    calls = [0] * n
    i, deepest = 0, 0
    deepest_mapping: dict[str, str] = {}
    ticks = 0

    def jump_back(k: int, conflict: set[int]) -> int:
        if not conflict:
            return -1  # nothing earlier can change this step's inputs
        h = max(conflict)
        conflicts[h] |= conflict - {h}
        return h

    while i >= 0:
        ticks += 1
        if ticks % 64 == 0:
            state.clock.check()
        if i == n:  # fully bound: a leaf that fails validation may be due to any step
            cand = finish(state, sp, mappings[n])
            if cand is not None or n == 0:
                return cand, n, mappings[n]
            state.stats.backtrack_failures += 1
            i = jump_back(n, set(range(n)))
            continue
        step, mapping = steps[i], mappings[i]
        inst = state.facts.instance_for(step, mapping)
        results = inst.all_results()
        if used[i] >= len(results):
            if calls[i] >= max_step_calls or inst.enumerated:
                used[i] = calls[i] = 0
                state.stats.backtrack_failures += 1
                i = jump_back(i, conflicts[i])
                continue
            calls[i] += 1
            state.facts.call(inst)
            continue
        r = results[used[i]]
        used[i] += 1
        nxt = dict(mapping)
        nxt.update(zip(step.outputs, r.outputs))
        mappings[i + 1] = nxt
        i += 1
        if i > deepest or (i == deepest and not deepest_mapping):
            deepest, deepest_mapping = i, nxt
        if i < n:
            used[i] = calls[i] = 0
            conflicts[i] = set(producers[i])
    failed = min(deepest, n - 1)
    return None, failed, mappings[failed] or deepest_mapping


def solve_bilevel(
    state: RunState, max_step_calls: int = 10, stream_order: str = "fail_first", initial_complexity: int = 0,
    success_cost: float = math.inf, reenable_disabled: bool = True,
) -> Candidate | None:
    best: Candidate | None = None
    limit = initial_complexity
    retired: list[StreamInstance] = []  # instances this run disabled after a failed refinement
    while True:
        state.clock.check()
        state.stats.iterations += 1
        state.stats.complexity = limit
        state.facts.expand(limit)
        if len(state.facts.opt_results) > MAX_OPTIMISTIC_RESULTS:
            raise PlanningError("optimistic instantiation does not terminate (generator cycle?); use adaptive")
        active = active_set(state.facts, limit)
        result = state.plan(state.build_problem(active.complexity), active=active)
        if result.outcome == "error":
            raise PlanningError(f"task planner failed: {result.message}")
        if not result.solved:
            if not pending_beyond(state.facts, limit) and result.proves_unsolvable:
                revived = [i for i in retired if not i.enumerated] if reenable_disabled else []
                if not revived:
                    return best  # raising the limit cannot change the task any more
                for inst in revived:
                    inst.disabled = False
                retired.clear()
                # nothing else is pending: the task changes first where a revived instance's result enters it
                levels = instance_levels(state.facts)
                limit = max(limit + 1, min(levels.get(id(i), limit + 1) for i in revived))
                continue
            limit += 1
            continue
        try:
            sp = extract_stream_plan(state, result.solution(), active)
        except PlanNotSupported as exc:
            tell_planner(state, f"The plan is not executable: {exc}")
            continue
        if state.facts.levels.refine(sp.steps, limit):
            continue  # the plan rested on shared objects: re-plan on the refined instances
        sp.steps = order_stream_plan(combine_optimizers(state, sp.steps, sp.action_plan), state.task.info, stream_order)
        state.stats.skeletons += 1
        cand, failed, mapping = backtrack(state, sp, max_step_calls)
        if cand is not None:
            if best is None or cand.cost < best.cost:
                best = cand
            if best.cost <= success_cost:
                return best
            continue
        if not sp.steps:
            continue
        tell_planner(state, refinement_failure(state, sp, failed))
        # a failed optimizer cluster has kept its infeasible facts out of later plans itself (optimizers.py)
        if is_cluster(state, sp.steps[failed]) or not add_failure_constraint(state, sp, failed, mapping):
            inst = state.facts.instance_for(sp.steps[failed], {})
            if not inst.disabled:
                inst.disabled = True
                retired.append(inst)
