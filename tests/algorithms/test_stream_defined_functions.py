"""A cost function that only a stream file defines (`(:function (NAME ?args) ...)`) needs no `:functions` entry in
the domain, as PDDLStream reads a program; a function neither declares is still an error."""

from __future__ import annotations

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import ALGORITHMS
from llmtamp.errors import ParseError
from llmtamp.pddl.parser import parse_domain
from llmtamp.streams import from_gen_fn

DOMAIN = """
(define (domain toll)
  (:predicates (Gate ?g) (Through))
  (:action pass
    :parameters (?g)
    :precondition (Gate ?g)
    :effect (and (Through) (increase (total-cost) (Toll ?g)) (increase (total-cost) 1))))
"""

STREAMS = """
(define (stream toll)
  (:stream find-gate :outputs (?g) :certified (Gate ?g))
  (:function (Toll ?g) (Gate ?g)))
"""


def test_parse_domain_declares_the_stream_files_functions_it_lacks():
    with pytest.raises(ParseError, match="undeclared function 'toll'"):
        parse_domain(DOMAIN, pddlstream=True)
    domain = parse_domain(DOMAIN, pddlstream=True, extra_functions={"toll": 1})
    assert {(f.name, len(f.params)) for f in domain.functions} == {("toll", 1), ("total-cost", 0)}
    with pytest.raises(ParseError, match="undeclared function 'toll'"):
        parse_domain(DOMAIN, pddlstream=True, extra_functions={"fee": 1})


def test_a_declared_function_keeps_its_declaration():
    declared = DOMAIN.replace("(:predicates", "(:functions (Toll ?gate)) (:predicates")
    domain = parse_domain(declared, pddlstream=True, extra_functions={"toll": 1})
    assert [p.name for f in domain.functions if f.name == "toll" for p in f.params] == ["?gate"]


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_solve_costs_a_plan_with_the_stream_defined_function(algorithm):
    problem = (DOMAIN, {}, STREAMS, {"find-gate": from_gen_fn(lambda: iter([(7,)])), "Toll": lambda g: g / 2},
               [], ("Through",))
    s = solve(problem, algorithm=algorithm, max_time=30)
    assert s.solved, s.reason
    assert s.plan == [("pass", (7,))]
    assert s.cost == pytest.approx(7 / 2 + 1)
