"""Engine settings: the parameters of the PDDLStream algorithms (`solve()` reads them, nothing else does)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from llmtamp.settings.convert import require


class Balance(StrEnum):
    """How ADAPTIVE measures search and sampling effort to keep them at search_sample_ratio."""

    WORK_UNITS = "work_units"  # deterministic units calibrated to Fast Downward: a seed reproduces the run
    WALL_CLOCK = "wall_clock"  # seconds, an LLM planner's latency counting as search (the reference, paper)


class StreamOrder(StrEnum):
    """How a stream plan's steps are ordered for binding (algorithms/stream_plan.py, order_stream_plan)."""

    RATIO = "ratio"  # lowest overhead / P(failure) first, ties in plan order (the reference, paper)
    FAIL_FIRST = "fail_first"  # ties between samplers: the one completing the least likely pairwise tests first


class OptimisticObjects(StrEnum):
    """What stands for a stream output not computed yet (algorithms/facts.py)."""

    PDDLSTREAM = "pddlstream"  # PDDLStream's two levels: objects shared per stream (PartialInputs), refined per plan
    UNIQUE = "unique"  # every instance its own objects from the start (PartialInputs(unique=True) for every stream)


class BindingPriority(StrEnum):
    """The order of ADAPTIVE's skeleton queue (algorithms/adaptive.py, SkeletonQueue.push)."""

    ATTEMPTS = "attempts"  # visits + the call indices bound so far, then depth (both profiles)
    PDDLSTREAM = "pddlstream"  # (not greedy, complexity + visits - calls, visits, remaining steps): skeleton.py


class GiveUp(StrEnum):
    """When ADAPTIVE gives up on an exhausted optimistic space (algorithms/adaptive.py, GIVE_UP)."""

    EMPTY_QUEUE = "empty_queue"
    NOTHING_NEW = "nothing_new"


@dataclass(frozen=True)
class EngineSettings:
    """Which field an algorithm reads: adaptive (search_sample_ratio, balance, results_per_visit, initial_complexity,
    max_complexity, reachieve, complexity_pass, give_up, binding_priority),
    bilevel (max_step_calls, initial_complexity, reenable_disabled), focused and incremental (max_complexity);
    adaptive, bilevel and focused (stream_order, and through the optimistic task unit_efforts, max_effort,
    effort_weight, eager_tests); adaptive and focused (replan_actions); all of them (unit_costs, success_cost,
    retract_stale, optimistic_objects, exogenous_steps)."""

    # ADAPTIVE: search time granted per unit of sampling time (packing-5, 8 seeds: 1 -> 20 s mean, 2 -> 9.3 s,
    # 4 -> 6.5 s; benchmarks/RESULTS.md)
    search_sample_ratio: float = 4.0
    balance: Balance = Balance.WORK_UNITS  # ADAPTIVE: what the ratio is measured in
    # ADAPTIVE: results of a binding's (shared) stream instance turned into children per visit; 0 = all drawn
    # so far at once (before issue 16, when each binding got a child per sample any binding ever drew:
    # packing-5 seed 7 popped 675k bindings for ~7k stream calls). 1: 20 seeds mean 13.8 -> 6.4 s, max 105 -> 20 s
    results_per_visit: int = 1
    # ADAPTIVE, BILEVEL, FOCUSED: order of a stream plan's steps; fail_first samples values that are tested
    # pairwise next to each other (ADAPTIVE packing-5, 20 seeds: stream calls 48k -> 20k, benchmarks/RESULTS.md
    # "stream order"); ratio is the reference's order
    stream_order: StreamOrder = StreamOrder.FAIL_FIRST
    initial_complexity: int = 0  # the first complexity limit of the optimistic expansion
    max_complexity: float = math.inf  # give up once the limit passes this (inf: until the time limit)
    max_step_calls: int = 10  # BILEVEL: sampler calls per plan step before backtracking
    # BILEVEL: before giving up, enable again the instances retired after failed refinements that can still give
    # samples (PDDLStream re-enables disabled instances as the complexity rises); false: give up (the paper's)
    reenable_disabled: bool = True
    unit_costs: bool = False  # plan with every action costing 1 (the domain's costs dropped)
    # ADAPTIVE, BILEVEL, FOCUSED: the optimistic facts of disabled or enumerated instances, and all resting on
    # them, stop joining into new instances until an achiever is live again (as PDDLStream rebuilds its
    # optimistic layer per iteration); false: they keep joining (cashpoint: ~10^5 instances, timeout)
    retract_stale: bool = True
    # what stands for an output not sampled yet: pddlstream shares one object per stream output (per the inputs a
    # stream's PartialInputs selects) until a plan uses it, then refines the instances it used (the reference,
    # paper); unique gives every instance its own objects at once (llmtamp: 179 against 420 planner calls on the
    # 7 domains, 3 seeds, and fewer LLM calls; benchmarks/RESULTS.md)
    optimistic_objects: OptimisticObjects = OptimisticObjects.UNIQUE
    success_cost: float = math.inf  # stop at the first plan cheaper than this (inf: the first plan)
    # ADAPTIVE: a skeleton's stream plan also holds the real stream results its plan rests on, bound as planned,
    # and drawn again once planning at a limit finds nothing new (PDDLStream's reachieve); false: real facts stay
    # fixed (PDDLStream's cashpoint and continuous_tamp/dual then time out on many draws)
    reachieve: bool = True
    # ADAPTIVE: after each planning call's timed sampling, every queued binding within the complexity limit is
    # processed until its complexity passes it, and a failed planning call grants no idle sampling (PDDLStream's
    # process_complexity, the reference, paper); false: at least IDLE_SAMPLING_UNITS of sampling after a failed
    # planning call instead (algorithms/adaptive.py)
    complexity_pass: bool = False
    # ADAPTIVE: when planning proves the optimistic space exhausted, the run gives up once no binding is queued
    # (empty_queue: a queued binding may still draw values that open new instances), or once processing the
    # queue until a binding draws a new value draws none (nothing_new: PDDLStream's process_until_new, the
    # reference, paper; a binding waiting for a failure below it that never comes draws nothing)
    give_up: GiveUp = GiveUp.EMPTY_QUEUE
    # ADAPTIVE: the order bindings are visited in. attempts: visits + the sum of the call indices a binding bound,
    # then the deeper first (both profiles, for now); pddlstream: PDDLStream's Binding.get_priority, a fresh binding
    # that is its skeleton's deepest first, then complexity + visits - calls, visits, fewer steps left. Under
    # `paper`'s results_per_visit = 0, attempts let packing-5 seeds 5 and 7 grow a 384k-binding queue and time
    # out (the reference solved 50/50); pddlstream solved seeds 0-9 but timed out on seeds 10 and 12
    # (benchmarks/RESULTS.md): not yet paper's
    binding_priority: BindingPriority = BindingPriority.ATTEMPTS
    # Stream effort (algorithms/effort.py), PDDLStream's solve() keywords with its defaults:
    unit_efforts: bool = False  # every finite stream effort counts 1 (p_success=0 stays infinite)
    max_effort: float = math.inf  # optimistic results whose total effort reaches this are not used
    # effort_weight: each optimistic action also costs weight x the effort of the stream results it rests on;
    # None: efforts add nothing (the plan uses the first achiever of each fact, as before)
    effort_weight: float | None = None
    # ADAPTIVE, FOCUSED: PDDLStream's solve(replan_actions=...): the actions after whose first occurrence in a plan
    # the stream results its StreamInfo(defer_fn=...) lets wait, and that are needed from there on, stay
    # unevaluated: the plan holds them as StreamAction steps (algorithms/defer.py); none: every result is evaluated
    replan_actions: tuple[str, ...] = ()
    # every algorithm: a plan resting on results of exogenous streams (a fluent condition in a stream's domain,
    # algorithms/exogenous.py) holds each as a StreamAction before the first action where its fluent conditions
    # hold (PDDLStream's first_from_stream), so the plan names the evaluations that depend on its states; false:
    # the plan's actions only (llmtamp before issue 26)
    exogenous_steps: bool = True
    # ADAPTIVE, BILEVEL, FOCUSED: a test (a stream without outputs, not fluent, not negated) whose inputs are all
    # real is called when the complexity limit reaches it, as StreamInfo(eager=True) makes PDDLStream do for the
    # streams it names, so the optimistic task holds its real outcome; false: it is assumed to hold until a plan
    # uses it (PDDLStream's default, both profiles). PDDLStream's motion (a connect per pair of confs, 1-2% true):
    # FOCUSED and ADAPTIVE solve it only with it; continuous_tamp/dual's ADAPTIVE needs it off (its skeletons
    # rest on untested cfree tests that reachieve resamples): benchmarks/RESULTS.md, "motion"
    eager_tests: bool = False

    def __post_init__(self) -> None:
        require(self.search_sample_ratio >= 0, "engine.search_sample_ratio", "must be >= 0 (0: greedy dives only)")
        require(self.initial_complexity >= 0, "engine.initial_complexity", "must be >= 0")
        require(self.max_complexity >= self.initial_complexity, "engine.max_complexity",
                "must be >= engine.initial_complexity")
        require(self.max_step_calls >= 1, "engine.max_step_calls", "must be >= 1")
        require(self.results_per_visit >= 0, "engine.results_per_visit", "must be >= 0 (0: all at once)")
        require(self.success_cost > 0, "engine.success_cost", "must be > 0")
        require(self.max_effort >= 0, "engine.max_effort", "must be >= 0 (inf: no limit)")
        require(self.effort_weight is None or 0 <= self.effort_weight < math.inf, "engine.effort_weight",
                "must be none or a finite number >= 0")
