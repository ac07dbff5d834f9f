"""Tests on real inputs are called as the complexity limit reaches them (engine.eager_tests).

A problem of ours shaped like PDDLStream's motion example, on a line: points are sampled in zones, `link` holds
between points at most 1 apart, and the goal (a derived predicate) is to stand on a point of the zone [3, 4]
starting from 0, so a plan takes at least 3 steps along sampled points. Without eager tests every pair of real
points is linked in the optimistic task until a plan uses the link; many pairs are too far apart, so the planner
kept proposing plans through links that fail, a planning call per failed link (FOCUSED: 35 of its 57 calls).
"""

from __future__ import annotations

import dataclasses
import json
import random
import re

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.settings import RunSettings, make_settings
from llmtamp.examples import blocksworld
from llmtamp.streams import from_gen_fn, from_test

DOMAIN = """
(define (domain line-roadmap)
  (:requirements :strips)
  (:predicates (Point ?p) (Zone ?z) (Link ?a ?b) (Inside ?p ?z) (At ?p) (Reached ?z))
  (:functions (Gap ?a ?b))
  (:action step
    :parameters (?a ?b)
    :precondition (and (Link ?a ?b) (At ?a))
    :effect (and (At ?b) (not (At ?a)) (increase (total-cost) (Gap ?a ?b))))
  (:derived (Reached ?z) (exists (?p) (and (Point ?p) (Zone ?z) (Inside ?p ?z) (At ?p)))))
"""

STREAMS = """
(define (stream line-roadmap)
  (:function (Gap ?a ?b) (and (Point ?a) (Point ?b)))
  (:stream sample-zone
    :inputs (?z) :domain (Zone ?z) :outputs (?p) :certified (and (Point ?p) (Inside ?p ?z)))
  (:stream link
    :inputs (?a ?b) :domain (and (Point ?a) (Point ?b)) :certified (Link ?a ?b)))
"""

ZONES = {"line": (0.0, 4.0), "goal": (3.0, 4.0)}
REACH = 1.0


def make_problem() -> PDDLStreamProblem:
    def sample(zone):
        low, high = ZONES[zone]
        rng = random.Random(sorted(ZONES).index(zone))  # the same points on every run
        while True:
            yield (round(rng.uniform(low, high), 3),)

    stream_map = {"sample-zone": from_gen_fn(sample),
                  "link": from_test(lambda a, b: a != b and abs(a - b) <= REACH),
                  "gap": lambda a, b: abs(a - b)}
    init = [("Point", 0.0), ("At", 0.0)] + [("Zone", z) for z in ZONES]
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, ("Reached", "goal"))


def _offline(*args):
    raise RuntimeError("sensor offline")


def check(plan) -> None:
    """A valid walk: from 0, every step at most REACH, ending in the goal zone."""
    at = 0.0
    for name, (a, b) in plan:
        assert name == "step" and a == at and abs(a - b) <= REACH
        at = b
    assert ZONES["goal"][0] <= at <= ZONES["goal"][1]


def failed_real_links(events) -> int:
    """Refinements that failed on a link between two real points (no `#` optimistic object among its inputs)."""
    texts = [json.loads(line).get("text", "") for line in events.read_text().splitlines()]
    return sum(bool(re.search(r"link\(([^#\s)]+) ([^#\s)]+)\)", t)) for t in texts)


@pytest.mark.parametrize("algorithm", ["focused", "adaptive"])
def test_eager_tests_keep_failing_links_out_of_the_plans(algorithm, tmp_path):
    runs = {}
    for eager in (True, False):
        events = tmp_path / f"{eager}.jsonl"
        s = solve(make_problem(), algorithm=algorithm, max_time=120, eager_tests=eager, event_log=events)
        assert s.solved
        check(s.plan)
        runs[eager] = (s.stats["planner_calls"], failed_real_links(events))
    assert runs[True][1] == 0  # every link between real points in the task holds
    assert runs[False][1] > 0
    if algorithm == "focused":  # one planning call per failed link: 22 against 57
        assert runs[True][0] * 2 < runs[False][0]


def test_both_profiles_keep_tests_optimistic_as_pddlstream():
    assert make_settings("paper").engine.eager_tests is False
    assert RunSettings().engine.eager_tests is False


def test_adaptive_gives_up_when_only_bindings_of_called_tests_are_queued():
    """A plan resting on a real test's result binds it as planned (reachieve); that binding waited in standby
    although its test can give nothing more, so when the sampler after it failed the run never gave up."""
    problem = blocksworld.make_problem(2)
    problem = dataclasses.replace(problem, stream_map={**problem.stream_map, "find-spot": from_gen_fn(_offline)})
    s = solve(problem, algorithm="adaptive", max_time=30, eager_tests=True)
    assert s.reason == "gave_up" and s.stats["planner_calls"] < 10
