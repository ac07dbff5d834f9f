"""BILEVEL enables its retired instances again before giving up (engine.reenable_disabled).

A problem of ours: a sampler counts 1, 2, 3, ... and only a number of at least 5 passes the test. With two
sampler calls per step, each refinement tries two new numbers and fails; the failure has no culprit among
the initial objects, so the test's optimistic instance is retired. Without re-enabling, nothing is left to
plan with after the first failure and the run gave up, although the sampler (an infinite generator, never
enumerated) would have given a passing number two refinements later (as in PDDLStream's motion example,
where BILEVEL gave up after 20 samples).
"""

from __future__ import annotations

import itertools

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import from_gen_fn, from_test

DOMAIN = """
(define (domain count)
  (:requirements :strips)
  (:predicates (Number ?x) (Big ?x) (Done))
  (:action take
    :parameters (?x)
    :precondition (and (Number ?x) (Big ?x))
    :effect (Done)))
"""

STREAMS = """
(define (stream count)
  (:stream sample-number
    :outputs (?x) :certified (Number ?x))
  (:stream test-big
    :inputs (?x) :domain (Number ?x) :certified (Big ?x)))
"""


def make_problem() -> PDDLStreamProblem:
    stream_map = {"sample-number": from_gen_fn(lambda: ((n,) for n in itertools.count(1))),
                  "test-big": from_test(lambda x: x >= 5)}
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, [], ("Done",))


@pytest.mark.parametrize("reenable", [True, False])
def test_bilevel_gives_up_only_when_retired_instances_cannot_give_more(reenable):
    s = solve(make_problem(), algorithm="bilevel", max_time=60, max_step_calls=2, reenable_disabled=reenable)
    samples = s.stats["evaluations_by_stream"]["sample-number"]
    if reenable:
        assert s.solved and s.plan == [("take", (5,))]
        assert samples == 5
    else:  # the earlier behaviour, kept by the paper profile: one refinement's two samples, then gave_up
        assert s.reason == "gave_up" and samples == 2


def test_bilevel_still_gives_up_when_the_retired_instances_are_exhausted():
    stream_map = dict(make_problem().stream_map, **{"sample-number": from_gen_fn(lambda: iter([(1,), (2,), (3,)]))})
    problem = PDDLStreamProblem(DOMAIN, STREAMS, stream_map, [], ("Done",))
    s = solve(problem, algorithm="bilevel", max_time=60, max_step_calls=2)
    assert s.reason == "gave_up" and s.stats["evaluations_by_stream"]["sample-number"] <= 4
