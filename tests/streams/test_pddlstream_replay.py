"""The replay of benchmarks/pddlstream_examples.py accepts valid plans and rejects wrong ones on its own."""

from __future__ import annotations

import random
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from pddlstream_replay import ReplayUnsupported, StreamStep, replay  # noqa: E402

DOMAIN = """
(define (domain hop)
  (:predicates (At ?x) (Num ?x) (Next ?x ?y) (Big ?x) (Free ?x ?y) (Blocked ?x))
  (:functions (Len ?x ?y))
  (:action hop :parameters (?x ?y)
    :precondition (and (At ?x) (Next ?x ?y) (not (Blocked ?y))
                       (forall (?z) (imply (Num ?z) (Free ?y ?z))))
    :effect (and (At ?y) (not (At ?x)) (increase (total-cost) (Len ?x ?y)))))
"""
STREAMS = """
(define (stream hop)
  (:stream next :inputs (?x) :domain (Num ?x) :outputs (?y) :certified (and (Num ?y) (Next ?x ?y)))
  (:stream big :inputs (?x) :domain (Num ?x) :certified (Big ?x))
  (:stream free :inputs (?x ?y) :domain (and (Num ?x) (Num ?y)) :certified (Free ?x ?y))
  (:function (Len ?x ?y) (and (Num ?x) (Num ?y))))
"""
CERT = [("num", 1), ("next", 0, 1), ("num", 2), ("next", 1, 2)]


def _problem(goal=("and", ("At", 2), ("Big", 2)), free=lambda a, b: True, nxt=None):
    stream_map = {"next": nxt or (lambda x: iter([[(x + 1,)]])), "big": lambda x: x >= 2, "free": free,
                  "len": lambda a, b: 10.0 * abs(b - a)}
    return (DOMAIN, {}, STREAMS, stream_map, [("At", 0), ("Num", 0)], goal)


def test_a_valid_plan_is_accepted_with_its_cost():
    r = replay(_problem(), [("hop", (0, 1)), ("hop", (1, 2))], CERT)
    assert r.valid, r.message
    assert r.cost == 20.0 and r.checked >= 2 and r.samples == 0


def test_a_step_without_its_stream_fact_is_rejected():
    r = replay(_problem(), [("hop", (0, 2))], CERT)
    assert not r.valid and "step 1" in r.message


def test_a_claimed_fact_the_stream_does_not_give_is_not_trusted():
    r = replay(_problem(nxt=lambda x: iter([[(x + 5,)]])), [("hop", (0, 1)), ("hop", (1, 2))], CERT)
    assert not r.valid and any("not re-derived" in n for n in r.notes)


def test_tests_decide_their_facts_closed_world():
    assert not replay(_problem(goal=("Big", 1)), [("hop", (0, 1))], CERT[:2]).valid  # big(1) is false
    blocked = replay(_problem(free=lambda a, b: (a, b) != (2, 0)), [("hop", (0, 1)), ("hop", (1, 2))], CERT)
    assert not blocked.valid and "step 2" in blocked.message  # the forall needs (Free 2 0)


def test_a_sampler_draw_is_accepted_as_a_sample():
    rng = random.Random(0)
    r = replay(_problem(goal=("At", 0.5), nxt=lambda x: iter([[(rng.random(),)] for _ in range(99)])),
               [("hop", (0, 0.5))], [("num", 0.5), ("next", 0, 0.5)])
    assert r.valid and r.samples == 1


DEFER_DOMAIN = """
(define (domain place)
  (:predicates (Region ?r) (Pose ?p) (Contain ?p ?r) (Conf ?q) (Kin ?q ?p) (Motion ?a ?t ?b) (AtConf ?q)
               (Placed ?p))
  (:action move :parameters (?a ?t ?b) :precondition (and (AtConf ?a) (Motion ?a ?t ?b))
    :effect (and (AtConf ?b) (not (AtConf ?a))))
  (:action place :parameters (?p ?r ?q) :precondition (and (Contain ?p ?r) (Kin ?q ?p) (AtConf ?q))
    :effect (Placed ?p)))
"""
DEFER_STREAMS = """
(define (stream place)
  (:stream test-pose :inputs (?p ?r) :domain (and (Pose ?p) (Region ?r)) :certified (Contain ?p ?r))
  (:stream sample-pose :inputs (?r) :domain (Region ?r) :outputs (?p) :certified (and (Pose ?p) (Contain ?p ?r)))
  (:stream inv-kin :inputs (?p) :domain (Pose ?p) :outputs (?q) :certified (and (Conf ?q) (Kin ?q ?p)))
  (:stream motion :inputs (?a ?b) :domain (and (Conf ?a) (Conf ?b)) :outputs (?t) :certified (Motion ?a ?t ?b)))
"""


def _defer_problem(motion=lambda a, b: iter([[((a, b),)]])):
    stream_map = {"test-pose": lambda p, r: False, "sample-pose": lambda r: iter([[(7,)]]),
                  "inv-kin": lambda p: iter([[(p + 1,)]]), "motion": motion}
    return (DEFER_DOMAIN, {}, DEFER_STREAMS, stream_map, [("Region", "r"), ("Conf", 0), ("AtConf", 0)],
            ("Placed", 7))


DEFER_CERT = [("region", "r"), ("pose", 7), ("contain", 7, "r"), ("conf", 8), ("kin", 8, 7), ("conf", 0)]


def test_a_fact_of_a_test_predicate_that_a_generator_gave_counts():
    # (Contain 7 r) comes from sample-pose; test-pose would say no, but a stream's fact holds whoever certifies it
    r = replay(_defer_problem(), [("move", (0, (0, 8), 8)), ("place", (7, "r", 8))],
               DEFER_CERT + [("motion", 0, (0, 8), 8)])
    assert r.valid, (r.message, r.notes)


def test_a_deferred_stream_step_is_made_and_its_outputs_replace_the_placeholders():
    plan = [StreamStep("motion", (0, 8), ("#t0",)), ("move", (0, "#t0", 8)), ("place", (7, "r", 8))]
    r = replay(_defer_problem(), plan, DEFER_CERT)
    assert r.valid, (r.message, r.notes)
    refused = replay(_defer_problem(motion=lambda a, b: iter([[]])), plan, DEFER_CERT)
    assert not refused.valid and "plan step 1: stream motion gives no output" in refused.message
    wrong = replay(_defer_problem(), [StreamStep("motion", (0, 7), ("#t0",)), ("move", (0, "#t0", 8))], DEFER_CERT)
    assert not wrong.valid and "step 1" in wrong.message  # the call's trajectory goes 0 -> 7, not 0 -> 8


def test_tests_over_facts_of_other_tests_reach_their_fixpoint():
    streams = STREAMS.replace("(:stream big :inputs (?x) :domain (Num ?x)", "(:stream big :inputs (?x) :domain (Num ?x)")
    streams = streams.replace(":certified (Free ?x ?y))", ":certified (Free ?x ?y))\n  (:stream big2 :inputs (?x) "
                              ":domain (Big ?x) :certified (Blocked ?x))")
    problem = list(_problem(goal=("At", 2)))
    problem[2] = streams
    problem[3] = {**problem[3], "big2": lambda x: True}
    r = replay(tuple(problem), [("hop", (0, 1)), ("hop", (1, 2))], CERT)
    assert not r.valid and "step 2" in r.message  # (Big 2) from one test, then (Blocked 2) from another


def test_checking_is_bounded_in_time():
    with pytest.raises(ReplayUnsupported, match="time bound"):
        replay(_problem(), [("hop", (0, 1)), ("hop", (1, 2))], CERT, deadline=time.monotonic() - 1)


EXO_DOMAIN = """
(define (domain scan)
  (:predicates (Obj ?x) (Scanned ?x) (Grasp ?x ?g) (Lift ?x ?g ?t) (Up ?x))
  (:action scan :parameters (?x) :precondition (Obj ?x) :effect (Scanned ?x))
  (:action raise :parameters (?x ?g ?t) :precondition (and (Lift ?x ?g ?t) (Scanned ?x)) :effect (Up ?x)))
"""
EXO_STREAMS = """
(define (stream scan)
  (:stream grasp :inputs (?x) :domain (and (Obj ?x) (Scanned ?x)) :outputs (?g) :certified (Grasp ?x ?g))
  (:stream lift :inputs (?x ?g) :domain (Grasp ?x ?g) :outputs (?t) :certified (Lift ?x ?g ?t)))
"""


def _exo_problem():
    stream_map = {"grasp": lambda x: iter([[(x + "-g",)]]), "lift": lambda x, g: iter([[(g + "-t",)]])}
    return (EXO_DOMAIN, {}, EXO_STREAMS, stream_map, [("Obj", "a")], ("Up", "a"))


def test_a_stream_step_with_a_fluent_domain_is_made_in_its_state():
    """PDDLStream's exogenous streams: the step (and one on its outputs) holds where the plan makes it, once its
    fluent condition holds there."""
    made = [StreamStep("grasp", ("a",), ("G",)), StreamStep("lift", ("a", "G"), ("T",))]
    r = replay(_exo_problem(), [("scan", ("a",)), *made, ("raise", ("a", "G", "T"))], [])
    assert r.valid, r.message
    early = replay(_exo_problem(), [*made, ("scan", ("a",)), ("raise", ("a", "G", "T"))], [])
    assert not early.valid and "plan step 1: the domain of stream grasp does not hold" in early.message


def test_a_large_test_join_checks_the_time_bound_between_its_atoms():
    # a roadmap's connect test joins every pair of confs: the bound must be consulted inside the join, not only
    # once per undecided binding (ADAPTIVE's motion certificates ran 129-346 s past a 60 s bound)
    from pddlstream_replay import Atom, _Facts, _join  # noqa: PLC0415

    facts = _Facts(("conf", f"q{i}") for i in range(300))
    calls = []

    def bound() -> None:
        calls.append(1)
        if len(calls) > 1:
            raise ReplayUnsupported("the replay ran past its time bound")

    with pytest.raises(ReplayUnsupported, match="time bound"):
        _join([Atom("conf", ("?a",)), Atom("conf", ("?b",))], ("?a", "?b"), facts, set(), on_time=bound)
    assert len(_join([Atom("conf", ("?a",)), Atom("conf", ("?b",))], ("?a", "?b"), facts, set())) == 300 * 300
