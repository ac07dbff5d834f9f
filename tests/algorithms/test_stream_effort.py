"""Stream effort as PDDLStream defines it: max_effort prunes optimistic results, effort_weight charges them in
the optimistic task, unit_efforts makes every finite effort 1, p_success=0 is an infinite effort."""

from __future__ import annotations

import math

import pytest

from llmtamp import PDDLStreamProblem, solve
from llmtamp.algorithms.effort import SEARCH_OVERHEAD, least_effort, stream_effort
from llmtamp.algorithms.instances import StreamInstance, StreamResult
from llmtamp.errors import ConfigError
from llmtamp.streams import StreamInfo, from_fn
from llmtamp.streams.parser import parse_stream_files

# A walk from 0 to a target (1 or 2): `hop` moves +1 after a `warm-up`, `jump` moves +2. Both samplers are a
# complexity level deep, so both plans are in the first optimistic task; without efforts the planner takes the
# one-step plan through the jump sampler.
DOMAIN = """
(define (domain walk)
  (:requirements :strips)
  (:predicates (At ?x) (Num ?x) (Hop ?x ?y) (Jump ?x ?y) (Target ?x) (Ready))
  (:action warm-up :parameters () :precondition (and) :effect (Ready))
  (:action hop :parameters (?x ?y) :precondition (and (Ready) (At ?x) (Hop ?x ?y)) :effect (and (At ?y) (not (At ?x))))
  (:action jump :parameters (?x ?y) :precondition (and (At ?x) (Jump ?x ?y)) :effect (and (At ?y) (not (At ?x)))))
"""
STREAMS = """
(define (stream walk)
  (:stream next-hop :inputs (?x) :domain (Num ?x) :outputs (?y) :certified (and (Num ?y) (Hop ?x ?y)))
  (:stream next-jump :inputs (?x) :domain (Num ?x) :outputs (?y) :certified (and (Num ?y) (Jump ?x ?y)))
  (:stream is-target :inputs (?x) :domain (Num ?x) :certified (Target ?x)))
"""
FOCUSED_FAMILY = ("adaptive", "focused", "bilevel")


def _problem() -> PDDLStreamProblem:
    stream_map = {"next-hop": from_fn(lambda x: (x + 1,) if x < 4 else None),
                  "next-jump": from_fn(lambda x: (x + 2,) if x < 4 else None),
                  "is-target": lambda x: x in (1, 2)}
    goal = ("exists", ["?x"], ("and", ("At", "?x"), ("Target", "?x")))
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, [("At", 0), ("Num", 0)], goal)


INFO = {"next-hop": StreamInfo(effort=1), "next-jump": StreamInfo(effort=50)}


def _actions(solution) -> list[str]:
    assert solution.solved, solution.reason
    return [name for name, _ in solution.plan]


@pytest.mark.parametrize("algorithm", FOCUSED_FAMILY)
def test_without_effort_options_the_shortest_plan_uses_the_costly_sampler(algorithm):
    s = solve(_problem(), algorithm=algorithm, max_time=60, stream_info=INFO)
    assert _actions(s) == ["jump"]


@pytest.mark.parametrize("algorithm", FOCUSED_FAMILY)
def test_max_effort_prunes_the_costly_stream(algorithm):
    s = solve(_problem(), algorithm=algorithm, max_time=60, stream_info=INFO, max_effort=10)
    assert _actions(s) == ["warm-up", "hop"]
    assert s.stats["evaluations_by_stream"].get("next-jump", 0) == 0  # never called, not even on real inputs


@pytest.mark.parametrize("algorithm", FOCUSED_FAMILY)
def test_effort_weight_changes_the_chosen_skeleton(algorithm):
    s = solve(_problem(), algorithm=algorithm, max_time=60, stream_info=INFO, effort_weight=1)
    assert _actions(s) == ["warm-up", "hop"]  # 2 actions + effort 1 beat 1 action + effort 50
    assert s.cost == 2  # the reported cost leaves the efforts out
    s = solve(_problem(), algorithm=algorithm, max_time=60, stream_info=INFO, effort_weight=1, unit_efforts=True)
    assert _actions(s) == ["jump"]  # unit efforts: 1 + 1 beats 2 + 1


def test_effort_weight_on_a_task_with_costs_reports_the_task_cost():
    costly = DOMAIN.replace("(:requirements :strips)", "(:requirements :strips :action-costs)").replace(
        "(not (At ?x))))\n  (:action jump", "(not (At ?x)) (increase (total-cost) 3)))\n  (:action jump").replace(
        ":effect (Ready))", ":effect (and (Ready) (increase (total-cost) 1)))")
    p = _problem()
    p.domain_pddl = costly.replace("(not (At ?x)))))", "(not (At ?x)) (increase (total-cost) 2))))")
    s = solve(p, algorithm="adaptive", max_time=60, stream_info=INFO)
    assert _actions(s) == ["jump"] and s.cost == 2
    s = solve(p, algorithm="adaptive", max_time=60, stream_info=INFO, effort_weight=0.5)
    assert _actions(s) == ["warm-up", "hop"] and s.cost == 4  # 1 + 3 + 0.5 x 1 < 2 + 0.5 x 50


@pytest.mark.parametrize("algorithm", FOCUSED_FAMILY)
def test_p_success_zero_is_infinite_effort_even_with_unit_efforts(algorithm):
    info = {"next-jump": StreamInfo(p_success=0)}
    p = _problem()
    p.stream_map["next-jump"] = from_fn(lambda x: None)  # never succeeds
    s = solve(p, algorithm=algorithm, max_time=60, stream_info=info, unit_efforts=True, effort_weight=1)
    assert _actions(s) == ["warm-up", "hop"]
    assert s.stats["evaluations_by_stream"]["next-jump"] == 1  # on the real 0 only, never on an optimistic value
    # an explicit effort overrides p_success, as in PDDLStream: the stream is optimistic again
    s = solve(_problem(), algorithm=algorithm, max_time=60, stream_info={"next-jump": StreamInfo(p_success=0, effort=1)})
    assert _actions(s) == ["jump"]


def test_stream_effort_follows_pddlstream():
    assert stream_effort(None) == pytest.approx(1e-6 / (1 - 1e-6) + 1e-6 * SEARCH_OVERHEAD / (1 - 1e-6))
    assert stream_effort(StreamInfo(p_success=0.5, overhead=2)) == pytest.approx(2 / 0.5 + 0.5 * 100 / 0.5)
    assert stream_effort(StreamInfo(p_success=0)) == math.inf
    assert stream_effort(StreamInfo(p_success=0), unit_efforts=True) == math.inf
    assert stream_effort(StreamInfo(p_success=0.01, overhead=1), unit_efforts=True) == 1
    assert stream_effort(StreamInfo(effort=7)) == 7
    with pytest.raises(ValueError, match="effort must be a number >= 0"):
        StreamInfo(effort=-1)


def test_least_effort_takes_the_cheapest_achiever_and_prunes_at_max_effort():
    file = parse_stream_files(STREAMS)
    hop, jump = (next(s for s in file.streams if s.name == n) for n in ("next-hop", "next-jump"))
    r_jump = StreamResult(StreamInstance(jump, ("0",)), ("#y0",), True)  # created first
    r_hop = StreamResult(StreamInstance(hop, ("0",)), ("#y0",), True)  # certifies (num #y0) too
    r_next = StreamResult(StreamInstance(hop, ("#y0",)), ("#y1",), True)
    cost = {"next-hop": 1.0, "next-jump": 50.0}
    effort, achiever = least_effort([("num", "0")], [r_jump, r_hop, r_next], lambda r: cost[r.stream.name])
    assert achiever[("num", "#y0")] is r_hop and effort[("num", "#y1")] == 2
    assert effort[("jump", "0", "#y0")] == 50 and effort[("num", "0")] == 0
    effort, achiever = least_effort([("num", "0")], [r_jump, r_hop, r_next], lambda r: cost[r.stream.name], 2)
    assert ("jump", "0", "#y0") not in effort and ("num", "#y1") not in effort and effort[("hop", "0", "#y0")] == 1


@pytest.mark.parametrize("key,value", [("max_effort", -1), ("effort_weight", -0.5), ("effort_weight", math.inf)])
def test_bad_effort_settings_are_refused_by_name(key, value):
    with pytest.raises(ConfigError, match=f"engine.{key}"):
        solve(_problem(), max_time=5, **{key: value})
