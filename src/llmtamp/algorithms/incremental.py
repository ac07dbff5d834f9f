"""INCREMENTAL: evaluate streams for real, breadth-first by complexity, and plan over the real facts only.

A stream with :fluents and outputs cannot be called before a plan says in which state it is needed: each of its
instances offers one optimistic result instead, the planner sees those facts beside the real ones, and a plan
using them is bound by calling the stream in each state it drives through (PDDLStream's INCREMENTAL refuses such
streams without pyplanners).
"""

from __future__ import annotations

import heapq
import itertools
import math

from llmtamp.algorithms.bindings import finish
from llmtamp.algorithms.instances import Fact, StreamInstance, StreamResult
from llmtamp.algorithms.levels import ActiveSet
from llmtamp.algorithms.optimizers import refuse_optimizers
from llmtamp.algorithms.run_state import Candidate, RunState
from llmtamp.algorithms.stream_plan import (
    PlanNotSupported,
    StreamPlan,
    extract_stream_plan,
    order_stream_plan,
)
from llmtamp.errors import PlanningError


def solve_incremental(state: RunState, max_complexity: float = math.inf, success_cost: float = math.inf) -> Candidate | None:
    refuse_optimizers(state.task, "incremental")
    queue: list = []
    tie = itertools.count()
    limit = 0
    best: Candidate | None = None
    per_state: dict[Fact, StreamResult] = {}  # optimistic facts of fluent streams with outputs -> their result

    def take_new() -> None:
        for inst in state.facts.instantiator.pop_pending(math.inf):
            if inst.stream.kind in ("function", "rule"):
                continue
            if inst.stream.fluents and inst.stream.outputs:
                r = _optimistic_result(state, inst)
                for f in r.certified():
                    per_state.setdefault(f, r)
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
        problem = state.build_problem(state.facts.evaluations.keys() | per_state.keys(), real_only=True) \
            if per_state else state.real_problem()
        result = state.plan(problem)
        if result.outcome == "error":
            raise PlanningError(f"task planner failed: {result.message}")
        if result.solved and per_state:
            learned = len(state.facts.failed) + len(state.facts.constraint_facts)
            cand = _bind_per_state(state, result.solution(), per_state)
            if cand is None and len(state.facts.failed) + len(state.facts.constraint_facts) > learned:
                continue  # a failure in a state (or of a negated test) is a fact now: re-plan on the same facts
        elif result.solved and _negated_tests_fail(state, result.solution()):
            continue  # their failures are facts now: re-plan on the same facts
        elif result.solved:
            cand = finish(state, StreamPlan([], result.solution(), {}), {})
        if result.solved:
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


def _optimistic_result(state: RunState, inst: StreamInstance) -> StreamResult:
    """The one optimistic result of a fluent stream's instance: new optimistic objects for its outputs."""
    outputs = tuple(state.table.new_optimistic(inst.stream.name, p) for p in inst.stream.outputs)
    return StreamResult(inst, outputs, True)


def _bind_per_state(state: RunState, plan: list[tuple[str, tuple[str, ...]]],
                    per_state: dict[Fact, StreamResult]) -> Candidate | None:
    """The plan bound: each fluent stream called in the state where the plan uses it, and the negated tests the
    plan assumes run; None when one of them fails (its failure is recorded, the search goes on)."""
    active = ActiveSet(math.inf, {**state.facts.evaluations, **{f: 0 for f in per_state}}, dict(per_state))
    try:
        sp = extract_stream_plan(state, plan, active)
    except PlanNotSupported:
        return None
    mapping: dict[str, str] = {}
    for step in order_stream_plan(sp.steps, state.task.info):
        inst = state.facts.instance_for(step, mapping)
        previous = inst.all_results()
        results = (state.facts.call(inst) if not inst.enumerated else []) or previous
        if not results:
            return None
        mapping.update(zip(step.outputs, results[-1].outputs))
    return finish(state, sp, mapping)
