"""ADAPTIVE's skeletons re-bind the real samples their plan rests on (engine.reachieve).

A problem of ours, shaped like PDDLStream's cashpoint: one sampler without inputs counts 1, 2, 3, ...; the goal
needs two different numbers summing to at least 13. The first plan uses the sampler's one optimistic number
twice and can never pass; later plans can only pick among the numbers drawn so far, and the k-th number lies at
complexity k. Without reachieve a passing pair (6 and 7 at the earliest) needs the complexity limit to reach
it, pair by pair; with it, the skeleton planned with two small numbers draws other numbers for them.
"""

from __future__ import annotations

import itertools

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.settings import make_settings
from llmtamp.settings.profiles import PROFILES
from llmtamp.streams import from_gen_fn, from_test

DOMAIN = """
(define (domain pair)
  (:requirements :strips)
  (:predicates (Number ?x) (Enough ?x ?y) (First ?x) (Second ?x ?y) (Started) (Done))
  (:action take-first
    :parameters (?x)
    :precondition (and (Number ?x) (not (Started)))
    :effect (and (First ?x) (Started)))
  (:action take-second
    :parameters (?x ?y)
    :precondition (and (First ?x) (Number ?y))
    :effect (Second ?x ?y))
  (:action finish
    :parameters (?x ?y)
    :precondition (and (Second ?x ?y) (Enough ?x ?y))
    :effect (Done)))
"""

STREAMS = """
(define (stream pair)
  (:stream sample-number
    :outputs (?x) :certified (Number ?x))
  (:stream test-enough
    :inputs (?x ?y) :domain (and (Number ?x) (Number ?y)) :certified (Enough ?x ?y)))
"""


def make_problem() -> PDDLStreamProblem:
    stream_map = {"sample-number": from_gen_fn(lambda: ((n,) for n in itertools.count(1))),
                  "test-enough": from_test(lambda x, y: x != y and x + y >= 13)}
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, [], ("Done",))


@pytest.mark.parametrize("reachieve", [True, False])
def test_a_skeleton_draws_other_values_for_the_samples_it_was_planned_with(reachieve):
    s = solve(make_problem(), algorithm="adaptive", max_time=60, max_complexity=4, reachieve=reachieve)
    if reachieve:
        assert s.solved
        (_, (x,)), (_, (x2, y)), (_, (x3, y2)) = s.plan
        assert x == x2 == x3 and y == y2 and x != y and x + y >= 13
        assert s.stats["evaluations_by_stream"]["sample-number"] >= 7  # past the limit's reach
    else:  # passing numbers were drawn (the first skeleton resampled its one number), but beyond the limit
        assert s.reason == "gave_up"
        assert s.stats["evaluations_by_stream"]["sample-number"] >= 7


def test_reachieve_solves_without_a_complexity_cap_in_fewer_planner_calls():
    on = solve(make_problem(), algorithm="adaptive", max_time=60, reachieve=True)
    off = solve(make_problem(), algorithm="adaptive", max_time=60, reachieve=False)
    assert on.solved and off.solved
    assert on.stats["planner_calls"] < off.stats["planner_calls"]


def test_both_profiles_reachieve_as_pddlstreams_adaptive_does():
    # the reference runs PDDLStream's ADAPTIVE, which plans with reachieve=True (use_skeletons): the default
    assert "engine.reachieve" not in PROFILES["paper"] and "engine.reachieve" not in PROFILES["llmtamp"]
    assert make_settings("paper").engine.reachieve is True
