"""The compiled task: the domain and the stream files are read once, and what the second reading of the stream
files used to check (their atoms against the domain's declarations) is still checked, located."""

from __future__ import annotations

import math

import pytest

from llmtamp import PDDLStreamProblem, solve
from llmtamp.algorithms.registry import RUNNERS
from llmtamp.algorithms.run_state import RunState
from llmtamp.errors import ParseError
from llmtamp.planners import FastDownwardPlanner
from llmtamp.planners.base import TaskPlanner
from llmtamp.streams import from_gen_fn
from llmtamp.streams import parser as stream_parser
from llmtamp.vocabulary import Base

DOMAIN = """(define (domain d) (:predicates (On ?a ?b) (Near ?a ?b) (Done))
 (:action go :parameters (?a ?b) :precondition (Near ?a ?b) :effect (Done)))"""
STREAMS = """(define (stream s)
  (:stream g :inputs (?a) :domain (On ?a)
    :outputs (?b) :certified (Near ?a ?b)))"""


def _problem(streams: str | list[str]) -> PDDLStreamProblem:
    return PDDLStreamProblem(DOMAIN, streams, {"g": from_gen_fn(lambda a: iter([(1,)]))}, [("On", "x", "y")], ("Done",))


def _solvable() -> PDDLStreamProblem:
    problem = _problem(STREAMS.replace("(On ?a)", "(On ?a ?a)"))
    problem.init = [("On", "x", "x")]
    return problem


def test_the_stream_files_are_read_once(monkeypatch):
    reads: list[str | None] = []
    real_read = stream_parser._StreamReader.read

    def counting_read(self, text):
        reads.append(self.file)
        return real_read(self, text)

    monkeypatch.setattr(stream_parser._StreamReader, "read", counting_read)
    good = STREAMS.replace("(On ?a)", "(On ?a ?a)")
    state = RunState(_problem([good, "(define (stream t))"]), planner=FastDownwardPlanner())
    state.planner.close()
    assert reads == ["stream0.pddl", "stream1.pddl"]  # one reading each (there were two)


def test_a_stream_atom_that_disagrees_with_the_domain_is_refused_where_it_stands():
    with pytest.raises(ParseError) as err:
        solve(_problem(STREAMS), max_time=5)
    assert (err.value.file, err.value.line, err.value.col) == ("stream.pddl", 2, 35)
    assert err.value.message == "predicate 'on' takes 2 arguments"


def test_every_algorithm_has_a_runner():
    assert set(RUNNERS) == set(Base)


def test_the_solution_carries_the_engines_counters_typed():
    s = solve(_solvable(), max_time=30)
    assert s.solved and s.run_stats.stream_evaluations == s.stats["stream_evaluations"] == 1
    assert s.run_stats.planner_calls == s.stats["planner_calls"] >= 1
    assert s.run_stats.as_dict().items() <= s.stats.items()


class _Recording(TaskPlanner):
    """Fast Downward behind a planner that records the keywords the engine passes."""

    def __init__(self, takes: bool):
        self.takes_action_costs = takes  # type: ignore[misc]
        self.inner = FastDownwardPlanner()
        self.keywords: list[set[str]] = []

    def solve(self, domain, problem, time_limit, max_cost=math.inf, **extra):
        self.keywords.append(set(extra))
        return self.inner.solve(domain, problem, time_limit, max_cost, **extra)

    def close(self):
        self.inner.close()


@pytest.mark.parametrize("takes", [False, True])
def test_action_costs_go_only_to_a_planner_that_declares_it_takes_them(takes):
    planner = _Recording(takes)
    try:
        s = solve(_solvable(), planner=planner, max_time=30, effort_weight=1)
    finally:
        planner.close()
    assert s.solved and planner.keywords
    assert all(k == ({"action_costs"} if takes else set()) for k in planner.keywords)
