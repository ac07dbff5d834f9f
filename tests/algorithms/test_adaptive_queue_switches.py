"""ADAPTIVE's complexity pass (engine.complexity_pass, PDDLStream's process_complexity) and when it gives up
(engine.give_up, its process_until_new).

After each planning call's timed sampling, the reference processes every queued binding within the complexity
limit until its complexity passes the limit. The problem is test_adaptive_reachieve's: one sampler without
inputs counts 1, 2, 3, ...; the goal needs two different numbers summing to at least 13, so the first plans
use the one optimistic number twice and their bindings fail until other plans appear.
"""

from __future__ import annotations

import itertools

import pytest
from test_adaptive_reachieve import make_problem

from llmtamp import solve
from llmtamp.algorithms.adaptive import SkeletonQueue
from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.errors import ConfigError
from llmtamp.settings import make_settings
from llmtamp.streams import from_gen_fn, from_list_gen_fn, from_test


def _spy_passes(monkeypatch) -> list[tuple[int, list]]:
    """Record, after every pass that found no plan, its limit and the bindings it left queued."""
    seen: list[tuple[int, list]] = []
    original = SkeletonQueue.complexity_pass

    def spy(self, limit, resample_planned=True):
        cand = original(self, limit, resample_planned)
        if cand is None:
            seen.append((limit, [b for _, _, b in self.heap]))
        return cand

    monkeypatch.setattr(SkeletonQueue, "complexity_pass", spy)
    return seen


def test_the_pass_leaves_no_binding_within_the_limit(monkeypatch):
    seen = _spy_passes(monkeypatch)
    # no timed sampling at all (ratio 0): only the greedy dives and the pass draw samples
    s = solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False,
              complexity_pass=True)
    assert s.solved
    assert seen and any(left for _, left in seen)
    for limit, left in seen:
        for b in left:
            assert b.complexity() > limit
            # a sampler without inputs, then tests on its numbers: the complexity is its largest call + 1
            assert b.complexity() == max(b.history + (b.calls_drawn(),)) + 1


def test_without_the_pass_a_failed_planning_call_grants_idle_sampling_instead(monkeypatch):
    seen = _spy_passes(monkeypatch)
    off = solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False)
    assert off.solved and not seen
    on = solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False,
               complexity_pass=True)
    # the pass draws only what the limit allows; the idle grant draws for 200 work units whatever the limit
    assert on.stats["evaluations_by_stream"]["sample-number"] < off.stats["evaluations_by_stream"]["sample-number"]


@pytest.mark.parametrize("profile, expected, per_visit", [("paper", True, 0), ("llmtamp", False, 1)])
def test_paper_runs_the_pass_as_the_reference_does(profile, expected, per_visit):
    engine = make_settings(profile).engine
    assert engine.complexity_pass is expected
    # the reference's visit binds every result its instance drew since the last (skeleton.py update_bindings)
    assert engine.results_per_visit == per_visit


# --- engine.give_up -------------------------------------------------------------------------------------------------
GIVE_UP_DOMAIN = """
(define (domain two-parts)
  (:requirements :strips)
  (:predicates (PartA ?a) (PartB ?b) (Done))
  (:action assemble
    :parameters (?a ?b)
    :precondition (and (PartA ?a) (PartB ?b))
    :effect (Done)))
"""

GIVE_UP_STREAMS = """
(define (stream two-parts)
  (:stream make-a :outputs (?a) :certified (PartA ?a))
  (:stream make-b :outputs (?b) :certified (PartB ?b)))
"""


def _no_part_b() -> PDDLStreamProblem:
    """Part A comes from an endless sampler, part B from one that has none: no plan exists, and the binding
    of make-a waits in standby (the failure below it, make-b's, does not depend on its value)."""
    stream_map = {"make-a": from_gen_fn(lambda: ((n,) for n in itertools.count())),
                  "make-b": from_gen_fn(lambda: iter(()))}
    return PDDLStreamProblem(GIVE_UP_DOMAIN, GIVE_UP_STREAMS, stream_map, [], ("Done",))


@pytest.mark.parametrize("give_up, reason", [("nothing_new", "gave_up"), ("empty_queue", "timeout")])
def test_an_exhausted_space_ends_the_run_once_the_queue_draws_nothing_new(give_up, reason):
    s = solve(_no_part_b(), algorithm="adaptive", max_time=5, give_up=give_up)
    assert s.reason == reason
    if give_up == "nothing_new":
        assert s.stats["run_time_s"] < 5
        # the waiting binding is looked at, not resampled: make-a was called for its one binding only
        assert s.stats["evaluations_by_stream"]["make-a"] == 1


def test_give_up_is_a_checked_setting_and_paper_takes_the_references():
    from llmtamp.errors import ConfigError

    with pytest.raises(ConfigError, match="give_up"):
        make_settings("llmtamp", {"engine.give_up": "never"})
    assert make_settings("paper").engine.give_up == "nothing_new"
    assert make_settings("llmtamp").engine.give_up == "empty_queue"


@pytest.mark.parametrize("priority", ["attempts", "pddlstream"])
def test_both_binding_priorities_solve(priority):
    assert solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False,
                 complexity_pass=True, results_per_visit=0, binding_priority=priority).solved


def test_pddlstream_priority_puts_a_fresh_deepest_binding_first(monkeypatch):
    tops = []
    original = SkeletonQueue.push

    def spy(self, b):
        original(self, b)
        priority = next(p for p, _, x in self.heap if x is b)
        tops.append((priority, b.visits, b.depth, self.heap[0][0]))

    monkeypatch.setattr(SkeletonQueue, "push", spy)
    assert solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False,
                 complexity_pass=True, results_per_visit=0, binding_priority="pddlstream").solved
    greedy = [t for t in tops if t[0][0] is False]
    assert greedy and all(visits == 0 for _, visits, _, _ in greedy)
    assert all(top[0] is False for *_, top in greedy)  # a greedy binding is never behind a non-greedy one
    assert any(t[0][0] is True and t[1] == 0 for t in tops)  # a fresh binding that is not the deepest waits


def test_an_unknown_binding_priority_is_refused():
    with pytest.raises(ConfigError, match="binding_priority"):
        make_settings("paper", {"engine.binding_priority": "random"})


# --- the first dive and the cached complexity ----------------------------------------------------------------------
BATCH_DOMAIN = """
(define (domain batches)
  (:requirements :strips)
  (:predicates (Pair ?a ?b) (Good ?a ?b) (Done))
  (:action finish
    :parameters (?a ?b)
    :precondition (and (Pair ?a ?b) (Good ?a ?b))
    :effect (Done)))
"""

BATCH_STREAMS = """
(define (stream batches)
  (:stream pick-a :outputs (?a) :certified (A ?a))
  (:stream pick-b :inputs (?a) :domain (A ?a) :outputs (?b) :certified (Pair ?a ?b))
  (:stream test-good :inputs (?a ?b) :domain (Pair ?a ?b) :certified (Good ?a ?b)))
"""


def _batches() -> PDDLStreamProblem:
    """Each sampler gives four values in one call (as a grasp list does); only a = 3, b = 30 passes the test."""
    stream_map = {"pick-a": from_list_gen_fn(lambda: iter([[(1,), (2,), (3,), (4,)]])),
                  "pick-b": from_list_gen_fn(lambda a: iter([[(10 * a + 1,), (20,), (30,), (40,)]])),
                  "test-good": from_test(lambda a, b: (a, b) == (3, 30))}
    return PDDLStreamProblem(BATCH_DOMAIN, BATCH_STREAMS, stream_map, [], ("Done",))


@pytest.mark.parametrize("priority", ["attempts", "pddlstream"])
def test_the_first_dive_follows_one_path_however_many_values_a_call_gives(monkeypatch, priority):
    dives: list[list[int]] = []
    original_greedy, original_process = SkeletonQueue.greedy, SkeletonQueue.process
    diving: list[list[int]] = []

    def greedy(self, skeleton):
        diving.append([])
        try:
            return original_greedy(self, skeleton)
        finally:
            dives.append(diving.pop())

    def process(self, b, resample_planned=True):
        if diving:
            diving[-1].append(b.depth)
        return original_process(self, b, resample_planned)

    monkeypatch.setattr(SkeletonQueue, "greedy", greedy)
    monkeypatch.setattr(SkeletonQueue, "process", process)
    s = solve(_batches(), algorithm="adaptive", max_time=60, results_per_visit=0, complexity_pass=True,
              binding_priority=priority)
    assert s.solved and [args for _, args in s.plan if len(args) == 2][-1] == (3, 30)
    assert dives
    for depths in dives:  # one binding per depth, each deeper than the last (PDDLStream's is_greedy)
        assert depths == sorted(set(depths)), depths


def test_a_bindings_kept_complexity_is_the_one_its_calls_give(monkeypatch):
    seen: list = []
    original = SkeletonQueue.complexity_pass

    def spy(self, limit, resample_planned=True):
        cand = original(self, limit, resample_planned)
        seen.extend(b for _, _, b in self.heap)
        return cand

    monkeypatch.setattr(SkeletonQueue, "complexity_pass", spy)
    assert solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=1, complexity_pass=True,
                 results_per_visit=0).solved
    assert seen
    for b in seen:
        kept = b.complexity()
        b._complexity = None  # recomputed from the plan
        assert b.complexity() == kept
        assert b.floor <= kept  # the pass's shortcut never skips a binding within its limit
