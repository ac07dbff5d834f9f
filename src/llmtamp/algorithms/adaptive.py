"""ADAPTIVE: keep every skeleton (stream plan) in a queue and split time between planning and sampling.

Each planning call may add a skeleton; bindings of all skeletons are sampled in priority order (fresh and
deep first, heavily visited last), with sampling effort kept near `search_sample_ratio` times planning effort
(both in deterministic work units, see WORK_UNITS; or, with `balance="wall_clock"`, in seconds as the
reference measured them, an LLM planner's latency counting as search time).
Every called instance stops offering optimistic outputs, so later plans must use real samples or new
instances; when planning fails, the complexity limit rises. Probabilistically complete: every binding is
revisited as its priority ages, and the limit grows without bound.

With `reachieve` (PDDLStream's ADAPTIVE), a skeleton also holds the real stream results its plan rests on, bound
as planned: once planning at a limit finds nothing new, a failure below them draws other values from the same
instances, so a skeleton found with two particular samples tries any two samples of those samplers (cashpoint:
two withdrawals from one sampler; continuous_tamp/dual: two colliding placements) instead of waiting for the
complexity limit to reach each new sample.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Collection

from llmtamp import timebase
from llmtamp.algorithms.bindings import Binding, Skeleton, finish
from llmtamp.algorithms.defer import check_replan_actions, defer_results
from llmtamp.algorithms.feedback import refinement_failure, tell_planner
from llmtamp.algorithms.levels import active_set, pending_beyond
from llmtamp.algorithms.run_state import Candidate, RunState
from llmtamp.algorithms.instances import StreamInstance, StreamResult
from llmtamp.algorithms.optimizers import combine_optimizers
from llmtamp.algorithms.stream_plan import PlanNotSupported, Step, extract_stream_plan, order_stream_plan
from llmtamp.errors import ConfigError, PlanningError
from llmtamp.pddl.costs import task_size

# WORK_UNITS: the search/sample balance is kept in deterministic work units (roughly milliseconds of this
# machine) instead of wall-clock seconds, so the same seed gives the same samples, plans and counters however
# loaded the machine is. A planner call costs PLAN_UNITS plus one unit per FACTS_PER_UNIT facts of its task
# (Fast Downward's translation is about linear in the task; the costs no ground action reads are not counted,
# pddl/costs.py task_size, as FD is not given them: a roadmap's Distance per pair of confs had made ADAPTIVE on
# PDDLStream's motion sample 4x for planning it never did); a stream call costs CALL_UNITS, plus
# INSTANCE_UNITS for every stream instance its new facts create (a new pose pairs with every pose so far, so
# instantiation grows quadratically with samples and soon dominates cheap stream calls); popping a binding
# without a call costs BOOKKEEPING_UNITS.
PLAN_UNITS = 50.0  # a warm Fast Downward call on a tiny task: ~45 ms here
FACTS_PER_UNIT = 5.0  # ~0.2 ms of translation and search per fact of the task (measured on packing-5 tasks)
CALL_UNITS = 1.0
INSTANCE_UNITS = 0.02  # ~20 us to create an instance and carry its optimistic result (relay example, 125k instances)
BOOKKEEPING_UNITS = 0.05
IDLE_SAMPLING_UNITS = 200.0  # sampling granted when there is nothing new to plan with
UNITS_PER_SECOND = 1000.0  # a work unit is about a millisecond: converts the idle grant for wall-clock balance
BALANCES = ("work_units", "wall_clock")
# when an exhausted optimistic space ends a run: once no binding is queued, or (PDDLStream's, skeleton.py
# `process` and `process_until_new`) once a pass over the queue draws no new value
GIVE_UP = ("empty_queue", "nothing_new")
BINDING_PRIORITIES = ("attempts", "pddlstream")  # engine.binding_priority


class SkeletonQueue:
    def __init__(self, state: RunState, wall_clock: bool = False, results_per_visit: int = 1,
                 priority: str = "attempts"):
        self.state = state
        self.priority = priority  # engine.binding_priority
        self.results_per_visit = results_per_visit  # 0: every result drawn so far at once
        self.wall_clock = wall_clock  # sample_units are then seconds spent sampling
        self.heap: list = []
        self.standby: list[Binding] = []  # not worth resampling until something downstream fails
        self.tie = itertools.count()
        self.skeletons: list[Skeleton] = []
        self.sample_units = 0.0
        self.deepest: dict[int, Binding] = {}  # per skeleton (its index), the first binding to reach its depth

    def __len__(self) -> int:
        """The bindings that can still draw a value (standby ones too: they can be resampled later). One that
        took every result of an enumerated instance (a real test bound as planned) is left out: counted, it kept
        a run whose space was exhausted from giving up."""
        return (sum(1 for _, _, b in self.heap if not b.exhausted())
                + sum(1 for b in self.standby if not b.exhausted()))

    def deepen(self, b: Binding) -> bool:
        """Whether `b` is its skeleton's deepest binding, the first to reach its depth (skeleton.py
        `update_best`, called for every binding made): only that one is greedy, so a skeleton's first dive
        follows one path however many results a step's instance gives at once."""
        best = self.deepest.get(b.skeleton.index)
        if best is None or best.depth < b.depth:
            best = self.deepest[b.skeleton.index] = b
        return best is b

    def is_deepest(self, b: Binding) -> bool:
        return self.deepest.get(b.skeleton.index) is b

    def push(self, b: Binding) -> None:
        priority: tuple
        deepest = self.deepen(b)
        if self.priority == "pddlstream":  # skeleton.py Binding.get_priority and is_greedy
            greedy = b.visits == 0 and deepest
            priority = (not greedy, b.complexity() + max(0, b.visits - b.calls_drawn()), b.visits,
                        len(b.skeleton.plan.steps) - b.depth, b.skeleton.index)
        else:
            priority = (b.visits + b.attempts, b.skeleton.prebound - b.depth, b.skeleton.index)
        heapq.heappush(self.heap, (priority, next(self.tie), b))

    def add(self, skeleton: Skeleton) -> Candidate | None:
        skeleton.rest_on(self.state.facts.evaluations.get)
        self.skeletons.append(skeleton)
        self.state.stats.skeletons += 1
        b = Binding(skeleton, 0)
        while b.depth < skeleton.prebound:  # bound as planned; they wait in standby until a failure needs them
            step = b.step()
            inst = b.instance = self.state.facts.instance_for(step, b.mapping)
            results = self._results(step, inst)
            if not results or results[0].outputs != step.outputs:
                break  # (cannot happen: a planned step's instance holds its result) bind it as any step
            b.visits = b.calls = 1
            child = Binding(skeleton, b.depth + 1, tuple(zip(step.outputs, step.outputs)),
                            attempts=b.attempts, parent=b, call_index=results[0].call_index)
            self.standby.append(b)
            b = child
        if b.done:
            cand = finish(self.state, skeleton.plan, b.mapping)
            if cand is None and b.parent is not None:
                b.report_failure(any_step=True)
            return cand
        self.push(b)
        return self.greedy(skeleton)

    def greedy(self, skeleton: Skeleton) -> Candidate | None:
        """Dive down a new skeleton one sample per step until the first failure: only the skeleton's deepest
        binding, never yet visited, is taken (PDDLStream's `greedily_process` and `is_greedy`). A grasp sampler
        gives its whole list in one call, so under `engine.results_per_visit = 0` taking every fresh binding
        dove into every sibling too (engineered ADAPTIVE packing-5 seed 7 under `paper`: 59 bindings from the
        first skeleton's dive, 11 as one path)."""
        deepest = 0
        while self.heap:
            b = self.heap[0][2]
            if b.skeleton is not skeleton or b.visits > 0 or not self.is_deepest(b):
                break
            heapq.heappop(self.heap)
            deepest = max(deepest, b.depth)
            cand = self.process(b)
            if cand is not None:
                return cand
        if skeleton.plan.steps and deepest < len(skeleton.plan.steps):
            tell_planner(self.state, refinement_failure(self.state, skeleton.plan, deepest))
        return None

    def process(self, b: Binding, resample_planned: bool = True) -> Candidate | None:
        """Visit `b` once: draw its step's next result(s) and push the children. A binding visited before waits
        in standby instead while no failure below depends on it, and a step bound as planned (reachieve) also
        unless `resample_planned`."""
        state = self.state
        if b.done:
            return finish(state, b.skeleton.plan, b.mapping)
        step = b.step()
        inst = b.instance  # a binding's mapping never changes: its step's instance is looked up once
        if inst is None:
            if any(a not in b.mapping for a in step.optimistic_needs):  # (mapped names are real samples)
                return None  # cannot happen in dependency order; drop defensively
            inst = b.instance = state.facts.instance_for(step, b.mapping)
        if b.visits and (not b.worth_resampling() or (not resample_planned and b.depth < b.skeleton.prebound)):
            self.standby.append(b)
            return None
        b.visits += 1
        b.flagged = False
        results = self._results(step, inst)
        if b.calls >= len(results) and not inst.enumerated:
            state.facts.call(inst, disable=True)
            results = self._results(step, inst)
        new = results[b.calls:b.calls + self.results_per_visit] if self.results_per_visit else results[b.calls:]
        b.calls += len(new)
        for r in new:
            # the value a real step (reachieve) was planned with costs no attempt: the first dive binds the
            # plan as planned, at the priority it had when real facts were no steps
            drawn = 0 if step.planned and r.outputs == step.outputs else r.call_index
            child = Binding(b.skeleton, b.depth + 1, tuple(zip(step.outputs, r.outputs)), attempts=b.attempts + drawn,
                            parent=b, call_index=r.call_index)
            if child.done:
                self.deepen(child)
                cand = finish(state, child.skeleton.plan, child.mapping)
                if cand is not None:
                    return cand
                child.report_failure(any_step=True)
                continue
            self.push(child)
        if not new:
            b.report_failure()  # this step gave nothing (this time): the steps it depends on may be to blame
        if not inst.enumerated or b.calls < len(results):
            self.push(b)
        elif not results:
            state.stats.backtrack_failures += 1
        return None

    @staticmethod
    def _results(step: Step, inst: StreamInstance) -> list[StreamResult]:
        """The results of `inst` in the order a binding of `step` takes them: for a real step (reachieve) on
        its own instance, the result the plan was found with first, so a skeleton's first dive binds the plan as
        planned; the other results (and new samples) follow in call order."""
        results = inst.all_results()
        if step.planned and step.outputs and inst.inputs == step.inputs:
            for i, r in enumerate(results):
                if r.outputs == step.outputs:
                    return results if i == 0 else [r] + results[:i] + results[i + 1:]
        return results

    def run_for(self, budget: float, resample_planned: bool = True) -> Candidate | None:
        """Process bindings until `budget` work units of sampling are spent (see WORK_UNITS); the steps bound as
        planned (reachieve) are drawn again only with `resample_planned`."""
        for b in self.standby:  # downstream failures since last time may make them worth sampling again
            self.push(b)
        self.standby.clear()
        end = self.sample_units + budget
        while self.heap and self.sample_units < end:
            self.state.clock.check()
            _, _, b = heapq.heappop(self.heap)
            cand = self._visit(b, resample_planned)
            if cand is not None:
                return cand
        return None

    def complexity_pass(self, limit: int, resample_planned: bool = True) -> Candidate | None:
        """Process every queued binding within complexity `limit`, again and again, until its complexity
        (Binding.complexity, which grows with each call it draws) passes the limit; new children within it
        too. PDDLStream's `process_complexity` (skeleton.py:382-397), run after each planning call's timed
        sampling (`process`, :437-445); its time counts as sampling."""
        beyond: list[Binding] = []
        cand = None
        while self.heap and cand is None:
            self.state.clock.check()
            _, _, b = heapq.heappop(self.heap)
            if b.floor > limit or b.complexity() > limit:
                beyond.append(b)
            else:
                cand = self._visit(b, resample_planned)
        for b in beyond:
            self.push(b)
        return cand

    def until_new(self) -> tuple[bool, Candidate | None]:
        """Process queued bindings until one draws a new stream result (whether one did, and a plan if one
        binds). The bindings not worth resampling go to standby as they come, so with none left to draw from
        the pass ends having drawn nothing (PDDLStream's `process_until_new`, skeleton.py:358-380)."""
        for b in self.standby:
            self.push(b)
        self.standby.clear()
        while self.heap:
            self.state.clock.check()
            _, _, b = heapq.heappop(self.heap)
            before = len(b.instance.all_results()) if b.instance is not None else 0
            cand = self._visit(b, resample_planned=True)
            if cand is not None:
                return True, cand
            if b.instance is not None and len(b.instance.all_results()) > before:
                return True, None
        return False, None

    def _visit(self, b: Binding, resample_planned: bool) -> Candidate | None:
        """`process` with its cost added to the sampling effort (see WORK_UNITS)."""
        calls, created = self.state.stats.stream_evaluations, self.state.facts.instantiator.created
        t0 = timebase.perf_counter()
        cand = self.process(b, resample_planned)
        if self.wall_clock:
            self.sample_units += timebase.perf_counter() - t0
        else:
            self.sample_units += (BOOKKEEPING_UNITS + CALL_UNITS * (self.state.stats.stream_evaluations - calls)
                                  + INSTANCE_UNITS * (self.state.facts.instantiator.created - created))
        return cand


def solve_adaptive(
    state: RunState,
    search_sample_ratio: float = 4.0,  # packing-5, 8 seeds: ratio 1 -> 20 s mean, 2 -> 9.3 s, 4 -> 6.5 s
    initial_complexity: int = 0,
    max_complexity: float = math.inf,
    success_cost: float = math.inf,
    balance: str = "work_units",
    results_per_visit: int = 1,
    stream_order: str = "fail_first",
    reachieve: bool = False,
    complexity_pass: bool = False,
    give_up: str = "empty_queue",
    replan_actions: Collection[str] = (),
    binding_priority: str = "attempts",
) -> Candidate | None:
    if binding_priority not in BINDING_PRIORITIES:
        raise ConfigError(f"adaptive: unknown binding_priority {binding_priority!r} "
                          f"(expected one of {', '.join(BINDING_PRIORITIES)})")
    if balance not in BALANCES:
        raise ConfigError(f"adaptive: unknown balance {balance!r} (expected one of {', '.join(BALANCES)})")
    if give_up not in GIVE_UP:
        raise ConfigError(f"adaptive: unknown give_up {give_up!r} (expected one of {', '.join(GIVE_UP)})")
    replan = check_replan_actions(state, replan_actions)
    wall_clock = balance == "wall_clock"
    queue = SkeletonQueue(state, wall_clock, results_per_visit, binding_priority)
    limit = initial_complexity
    best: Candidate | None = None
    search_units = 0.0
    while limit <= max_complexity:
        state.clock.check()
        state.stats.iterations += 1
        state.stats.complexity = limit
        state.facts.expand(limit)
        cand = None
        active = active_set(state.facts, limit)
        problem = state.build_problem(active.complexity)
        result = state.plan(problem, active=active)
        search_units = (state.stats.search_time_s if wall_clock else
                        search_units + PLAN_UNITS + task_size(state.facts.domain, problem) / FACTS_PER_UNIT)
        state.events.emit("iteration", iteration=state.stats.iterations, complexity=limit, skeletons=len(queue.skeletons), queue=len(queue))
        if result.outcome == "error":
            raise PlanningError(f"task planner failed: {result.message}")
        failed = not result.solved
        if result.solved:
            try:
                sp = extract_stream_plan(state, result.solution(), active, reachieve)
            except PlanNotSupported as exc:
                state.events.emit("unsupported_plan", reason=str(exc))
                tell_planner(state, f"The plan is not executable: {exc}")
                sp = None
            if sp is not None and state.facts.levels.refine(sp.steps, limit):
                continue  # on shared objects: re-plan on the refined instances before sampling (PDDLStream)
            if sp is not None:  # steps bound as planned (reachieve) first, in dependency order
                defer_results(state, sp, replan)
                sp.steps = [s for s in sp.steps if s.planned] + order_stream_plan(combine_optimizers(
                    state, [s for s in sp.steps if not s.planned], sp.action_plan), state.task.info, stream_order)
                cand = queue.add(Skeleton(sp, len(queue.skeletons), result.cost or 0.0))
        else:
            if not pending_beyond(state.facts, limit) and result.proves_unsolvable:
                if not len(queue):
                    return best  # the optimistic space is exhausted: nothing can be found
                if give_up == "nothing_new":
                    drawn, cand = queue.until_new()
                    if cand is None and not drawn:
                        return best  # and no binding gives a new value (PDDLStream's process_until_new)
            limit += 1
        if cand is None:
            budget = search_sample_ratio * search_units - queue.sample_units
            if failed and not complexity_pass:
                idle = IDLE_SAMPLING_UNITS / UNITS_PER_SECOND if wall_clock else IDLE_SAMPLING_UNITS
                budget = max(budget, idle)  # nothing new to plan with: sample
            # the real values a skeleton was planned with are drawn again only once planning at this limit
            # found nothing new: while it does, the planner picks among the values there are
            cand = queue.run_for(max(budget, 0.0), resample_planned=failed)
            if cand is None and complexity_pass:
                cand = queue.complexity_pass(limit, resample_planned=failed)
        if cand is not None:
            if best is None or cand.cost < best.cost:
                best = cand
                state.events.emit("solution", cost=cand.cost, length=len(cand.plan))
            if best.cost <= success_cost:
                return best
    return best

