"""The replay of benchmarks/pddlstream_examples.py accepts valid plans and rejects wrong ones on its own."""

from __future__ import annotations

import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from pddlstream_replay import replay  # noqa: E402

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
