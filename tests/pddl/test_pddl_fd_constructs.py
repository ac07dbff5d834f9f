"""What Fast Downward's translator reads, llmtamp reads with the same meaning; what it refuses is named."""

from __future__ import annotations

from pathlib import Path

import pytest

from llmtamp.errors import ParseError
from llmtamp.pddl import Param, parse_domain, parse_problem, write_domain, write_problem
from llmtamp.pddl.files import load_domain, load_problem
from llmtamp.pddl.semantics import Universe
from llmtamp.pddl.validate import validate_plan
from llmtamp.pddl.writer import write_params

CORPUS = Path(__file__).parent / "corpus"


def test_a_variable_glued_to_a_name_is_its_own_token():
    glued = load_domain(CORPUS / "zenotravel_domain.pddl")
    spaced = parse_domain((CORPUS / "zenotravel_domain.pddl").read_text().replace("?", " ?"))
    assert glued == spaced
    refuel = glued.action("refuel")
    assert str(refuel.precondition.parts[0]) == "(aircraft ?a)"
    d = parse_domain("(define (domain g) (:predicates (p ?x ?y)) (:action a :parameters (?x?y) :precondition (p?x?y)"
                     " :effect (not (p ?x ?y))))")
    assert [p.name for p in d.actions[0].params] == ["?x", "?y"]


def test_a_predicate_declaration_may_repeat_a_parameter_name_an_action_may_not():
    d = load_domain(CORPUS / "logistics_repeated_names_domain.pddl")
    assert [p.name for p in d.predicate("in").params] == ["?obj", "?obj"]
    assert parse_domain(write_domain(d)) == d
    with pytest.raises(ParseError, match="duplicate name '\\?x'"):
        parse_domain("(define (domain r) (:predicates (p ?x ?y)) (:action a :parameters (?x ?x) :effect (p ?x ?x)))")


def test_a_type_with_two_parents_belongs_to_both():
    d = load_domain(CORPUS / "storage_domain.pddl")
    assert ("area", "object") in d.types and ("area", "surface") in d.types
    assert d.supertypes("storearea") == ["storearea", "area", "surface", "object"]
    assert parse_domain(write_domain(d)) == d
    universe = Universe(d, (Param("s1", "storearea"),))
    assert universe.is_a("s1", "surface") and universe.of("surface") == ["s1"]
    # a surface parameter takes a storearea: lift's ?a2 - area and drop's objects use it
    problem = load_problem(CORPUS / "storage_p1.pddl", d)
    check = validate_plan(d, problem, [("go-out", ("hoist0", "depot0-1-1", "depot0-1-2"))])
    assert check.reason == "bad_arguments" and "depot0-1-2 is not a transitarea" in check.message


def test_cyclic_types_are_refused_also_through_a_second_parent():
    with pytest.raises(ParseError, match="cyclic type hierarchy"):
        parse_domain("(define (domain c) (:types a - object b - a a - b))")


def test_either_is_read_in_predicate_declarations_and_refused_elsewhere_by_name():
    d = load_domain(CORPUS / "storage_domain.pddl")
    assert [p.type for p in d.predicate("in").params] == ["(either storearea crate)", "place"]
    assert "(in ?x - (either storearea crate) ?p - place)" in write_domain(d)
    base = "(define (domain e) (:requirements :typing) (:types a b) (:predicates (p ?x - a)) {})"
    with pytest.raises(ParseError, match="'either' types are only read in predicate declarations"):
        parse_domain(base.format("(:action go :parameters (?x - (either a b)) :effect (p ?x))"))
    with pytest.raises(ParseError, match="unknown type 'c'"):
        parse_domain(base.format("").replace("(p ?x - a)", "(p ?x - (either a c))"))
    with pytest.raises(ParseError, match="expected a type name or \\(either TYPE ...\\)"):
        parse_domain(base.format("").replace("(p ?x - a)", "(p ?x - (a b))"))


def test_writer_types_every_name_of_a_list_that_has_a_typed_one():
    assert write_params((Param("?o"), Param("?b", "box"))) == "?o - object ?b - box"
    assert write_params((Param("?a"), Param("?b"))) == "?a ?b"
    assert write_params((Param("a", "t"), Param("b", "t"), Param("c"))) == "a b - t c - object"
    d = load_domain(CORPUS / "packing_mixed_types_domain.pddl")
    text = write_domain(d)
    for written in ("(:constants spare - object lid - box)", "(:derived (ready ?o - object ?b - box)",
                    ":parameters (?o - object ?b - box)", "(forall (?x - object ?c - crate)"):
        assert written in text
    problem = load_problem(CORPUS / "packing_mixed_types_unsolvable.pddl", d)
    assert "(:objects thing - object other - box)" in write_problem(problem)
    assert parse_problem(write_problem(problem), d) == problem


def test_requirements_fast_downward_refuses_are_read():
    d = load_domain(CORPUS / "cave_costs_domain.pddl")
    assert ":numeric-fluents" in d.requirements
    with pytest.raises(ParseError, match="unsupported requirement :durative-actions"):
        parse_domain("(define (domain t) (:requirements :strips :durative-actions))")
