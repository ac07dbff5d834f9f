"""PDDLStream programs run as PDDLStream reads them: no shims for the forms its examples use."""

from __future__ import annotations

import dataclasses

import pytest

from llmtamp import PDDLStreamProblem, solve
from llmtamp.algorithms.api import ALGORITHMS
from llmtamp.algorithms.run_state import RunState
from llmtamp.errors import ValidationError
from llmtamp.planners.fast_downward import FastDownwardPlanner
from llmtamp.streams import StreamInfo, WildOutput, from_fn, from_gen_fn

# no (:functions (total-cost)), a repeated predicate, and Next / Succ / Small declared nowhere in the domain
DOMAIN = """
(define (domain count-up)
  (:requirements :strips :action-costs)
  (:predicates (At ?x) (Num ?x) (Num ?x))
  (:action step
    :parameters (?x ?y)
    :precondition (and (At ?x) (Next ?x ?y))
    :effect (and (At ?y) (not (At ?x)) (increase (total-cost) 1))))
"""
STREAMS_A = """
(define (stream count-a)
  (:stream next :inputs (?x) :domain (and (Num ?x) (Small ?x)) :outputs (?y) :certified (and (Num ?y) (Succ ?x ?y)))
  (:stream small :inputs (?x) :domain (Num ?x) :certified (Small ?x))
  (:stream is-target :inputs (?x) :domain (Num ?x) :certified (Target ?x)))
"""
STREAMS_B = """
(define (stream count-b)
  (:rule :inputs (?x ?y) :domain (Succ ?x ?y) :certified (Next ?x ?y)))
"""


def _problem(**changes) -> PDDLStreamProblem:
    stream_map = {
        "next": lambda x: iter([[(x + 1,)]]),  # PDDLStream's list-generator contract, as a plain callable
        "small": lambda x: x < 5,  # a plain test
        "is-target": lambda x: x == 3,
        "motion": lambda a, b: None,  # a key no stream file declares: ignored, as PDDLStream does
    }
    goal = ("exists", ["?y"], ("and", ("At", "?y"), ("Target", "?y")))
    p = PDDLStreamProblem(DOMAIN.replace("(Num ?x) (Num ?x)", "(Num ?x) (Num ?x) (Target ?x)"), [STREAMS_A, STREAMS_B],
                          stream_map, [("At", 0), ("Num", 0)], goal)
    return dataclasses.replace(p, **changes)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_pddlstream_program_runs_unchanged(algorithm):
    s = solve(_problem(), algorithm=algorithm, max_time=60)
    assert s.solved, s.reason
    assert s.plan == [("step", (0, 1)), ("step", (1, 2)), ("step", (2, 3))]
    assert s.cost == 3 and s.stats["stream_errors"] == 0
    assert set(s.stats["evaluations_by_stream"]) <= {"next", "small", "is-target"}  # rules are not stream calls


@pytest.mark.parametrize("form", ["gen", "fn", "list"])
def test_adapters_and_plain_return_values(form):
    nxt = {"gen": from_gen_fn(lambda x: iter([(x + 1,)])), "fn": from_fn(lambda x: (x + 1,)),
           "list": lambda x: [(x + 1,)]}[form]
    p = _problem(stream_map={"next": nxt, "small": from_fn(lambda x: () if x < 5 else None), "is-target": lambda x: x == 3})
    s = solve(p, algorithm="focused", max_time=60)
    assert s.solved and len(s.plan) == 3


def test_no_stream_file_is_a_plain_planning_problem():
    domain = DOMAIN.replace("(Next ?x ?y)", "(Succ ?x ?y)").replace("(Num ?x) (Num ?x)", "(Num ?x) (Succ ?x ?y)")
    init = [("At", 0), ("Succ", 0, 1), ("Succ", 1, 2)]
    s = solve(PDDLStreamProblem(domain, None, {"extra": print}, init, ("At", 2)), algorithm="adaptive", max_time=30)
    assert s.solved and s.plan == [("step", (0, 1)), ("step", (1, 2))]


def test_wild_outputs_add_their_facts():
    def nxt(x):
        yield WildOutput([(x + 1,)], [("Succ", x + 1, x + 2), ("Num", x + 2)])  # also tells the step after

    calls = []

    def small(x):
        calls.append(x)
        return x < 5

    p = _problem(stream_map={"next": from_gen_fn(nxt), "small": small, "is-target": lambda x: x == 3})
    s = solve(p, algorithm="incremental", max_time=60)
    assert s.solved and s.plan[-1] == ("step", (2, 3))
    assert ("succ", 1, 2) in s.certificate and s.stats["stream_errors"] == 0


def test_a_malformed_wild_fact_is_a_reported_stream_error():
    p = _problem(stream_map={"next": from_gen_fn(lambda x: iter([WildOutput([(x + 1,)], [("Nope", 1)])])),
                             "small": lambda x: x < 5, "is-target": lambda x: x == 3})
    s = solve(p, algorithm="incremental", max_time=60)
    assert s.solved and s.stats["stream_errors"] >= 1 and "wild fact" in s.stats["first_errors"]["next"]


def test_a_test_with_success_probability_zero_is_never_assumed():
    state = RunState(_problem(), planner=FastDownwardPlanner(), stream_info={"small": StreamInfo(p_success=0)})
    try:
        state.facts.expand(10)
        optimistic = {r.stream.name for r in state.facts.opt_results}
        assert "small" not in optimistic and "next" in optimistic
        assert ("small", "v0") in state.facts.evaluations or ("small", "0") in {f[:2] for f in state.facts.evaluations}
        assert state.stats.evaluations_by_stream["small"] == 1  # called on the real 0, never on #y
    finally:
        state.planner.close()


def test_typed_domains_are_refused_with_a_message():
    typed = DOMAIN.replace("(:predicates", "(:types num)\n  (:predicates").replace(":parameters (?x ?y)", ":parameters (?x ?y - num)")
    with pytest.raises(ValidationError, match=r"typed parameters \(num\).*untyped"):
        solve(_problem(domain_pddl=typed), max_time=10)


def test_instantiation_checks_the_deadline():
    """A quadratic join over 1,500 initial facts (2.25 M test instances) must stop at the time limit."""
    streams = "(define (stream pairs) (:stream far :inputs (?a ?b) :domain (and (Num ?a) (Num ?b)) :certified (Far ?a ?b)))"
    domain = DOMAIN.replace("(Next ?x ?y)", "(Far ?x ?y)")
    init = [("At", 0)] + [("Num", i) for i in range(1500)]
    p = PDDLStreamProblem(domain, streams, {"far": lambda a, b: True}, init, ("At", 1))
    s = solve(p, algorithm="adaptive", max_time=1.0)
    assert s.reason == "timeout" and s.stats["run_time_s"] < 10
