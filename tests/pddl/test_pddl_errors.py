"""Semantic and syntax errors carry the exact file:line:col of the offending token."""

from __future__ import annotations

from pathlib import Path

import pytest

from llmtamp.errors import ParseError
from llmtamp.pddl import parse_domain, parse_problem
from llmtamp.pddl.files import load_domain, read_source
from llmtamp.pddl.validate import parse_plan

CORPUS = Path(__file__).parent / "corpus"

DOMAIN = """(define (domain d)
  (:requirements :strips :typing)
  (:types block - object)
  (:predicates (on ?x - block ?y - block) (clear ?x))
  (:action a
    :parameters (?x - block)
    :precondition {pre}
    :effect (clear ?x)))
"""


def _error(fn, *args) -> ParseError:
    with pytest.raises(ParseError) as info:
        fn(*args)
    return info.value


def _domain_error(pre: str) -> ParseError:
    return _error(parse_domain, DOMAIN.format(pre=pre), "d.pddl")


@pytest.mark.parametrize(
    "pre,col,message",
    [
        ("(onn ?x ?x)", 20, "undeclared predicate 'onn'"),
        ("(on ?x)", 19, "predicate 'on' takes 2 arguments, got 1"),
        ("(on ?x ?z)", 26, "unbound variable ?z"),
        ("(and (clear ?x) (on ?x k))", 42, "unknown object 'k'"),
        ("(exists (?y - brick) (on ?x ?y))", 33, "unknown type 'brick'"),
        ("(forall (?x - block) (on ?x ?x))", 27, "quantified variable ?x shadows"),
        ("(not (clear ?x) (clear ?x))", 19, "'not' takes one formula"),
        ("(?p ?x)", 20, "got the variable '?p'"),
    ],
)
def test_domain_semantic_errors_are_located(pre, col, message):
    exc = _domain_error(pre)
    assert (exc.file, exc.line, exc.col) == ("d.pddl", 7, col)
    assert message in exc.message
    assert exc.located().startswith(f"d.pddl:7:{col}: ")


def test_unbalanced_parentheses_are_located():
    exc = _domain_error("(clear ?x")  # the missing ')' leaves the outer (define ...) open
    assert (exc.line, exc.col) == (1, 1)
    assert exc.message == "unclosed '(' (missing ')'); judging by the indentation, the '(' at 7:19 lacks its ')'"
    text = DOMAIN.format(pre="(clear ?x)").replace("(:predicates", "(:predicates\n   ").replace("(clear ?x))\n", "(clear ?x)\n  )\n")
    exc = _error(parse_domain, text[: text.rindex(")")], "d.pddl")  # a closing paren on its own line is no hint
    assert exc.message == "unclosed '(' (missing ')')"
    exc = _domain_error("(clear ?x))")
    assert (exc.line, exc.col, exc.message) == (8, 24, "unexpected ')'")


def test_unknown_type_in_parameters_and_declarations():
    text = DOMAIN.format(pre="(clear ?x)").replace("(?x - block)", "(?x - blok)")
    exc = _error(parse_domain, text, "d.pddl")
    assert (exc.line, exc.col, exc.message) == (6, 23, "unknown type 'blok'")
    exc = _error(parse_domain, "(define (domain d)\n  (:predicates (p ?x - thing)))", "d.pddl")
    assert (exc.line, exc.col) == (2, 24)


def test_effect_errors():
    base = DOMAIN.format(pre="(clear ?x)")
    exc = _error(parse_domain, base.replace(":effect (clear ?x)", ":effect (clear ?y)"), "d.pddl")
    assert (exc.line, exc.col, exc.message) == (8, 20, "unbound variable ?y")
    exc = _error(parse_domain, base.replace(":effect (clear ?x)", ":effect (increase (total-cost) 1)"), "d.pddl")
    assert (exc.line, exc.col, exc.message) == (8, 24, "undeclared function 'total-cost'")


def test_unstratifiable_axioms_are_located_at_the_derived_rules():
    text = "(define (domain d)\n (:predicates (p) (q))\n (:derived (p) (not (q)))\n (:derived (q) (not (p))))"
    exc = _error(parse_domain, text, "d.pddl")
    assert (exc.line, exc.col) == (3, 2) and "stratifiable" in exc.message


def test_problem_errors_are_located():
    domain = load_domain(CORPUS / "blocks_axioms_domain.pddl")
    text = (CORPUS / "blocks_axioms_p3.pddl").read_text()
    cases = [
        (text.replace("(on c a)", "(on c z)"), (4, 46), "unknown object 'z'"),
        (text.replace("(on c a)", "(onto c a)"), (4, 41), "undeclared predicate 'onto'"),
        (text.replace("(on a b)", "(on a)"), (5, 15), "predicate 'on' takes 2 arguments, got 1"),
        (text.replace("(:goal (and", "(:goal (and (exists (?q) (on ?q ?r))"), (5, 35), "unbound variable ?r"),
        (text.replace("(:objects a b c)", "(:objects a b - block c)"), (3, 19), "unknown type 'block'"),
        (text.replace("(:domain blocks-derived)", "(:domain other)"), (2, 12), "problem is for domain 'other'"),
    ]
    for bad, (line, col), message in cases:
        exc = _error(parse_problem, bad, domain, "p.pddl")
        assert (exc.file, exc.line, exc.col) == ("p.pddl", line, col), (message, exc)
        assert message in exc.message


def test_nesting_depth_is_limited_not_a_recursion_error():
    text = DOMAIN.format(pre="(not " * 300 + "(clear ?x)" + ")" * 300)
    exc = _domain_error("(not " * 300 + "(clear ?x)" + ")" * 300)
    assert "nested deeper" in exc.message and exc.line == 7
    assert text  # the text itself is well formed; only its depth is refused


def test_file_errors(tmp_path):
    exc = _error(read_source, tmp_path / "missing.pddl")
    assert exc.file.endswith("missing.pddl") and exc.line is None and "cannot read" in exc.message
    bad = tmp_path / "bad.pddl"
    bad.write_bytes(b"(define (domain d)\n  (:predicates (p\xe9)))\n")
    exc = _error(read_source, bad)
    assert (exc.line, exc.col) == (2, 18) and "UTF-8" in exc.message


def test_plan_file_errors():
    assert parse_plan("; cost = 2 (unit cost)\n(PICKUP a)\n(stack a b) ; trailing\n") == [
        ("pickup", ("a",)), ("stack", ("a", "b"))]
    for text, where in [("(pickup a)\n(stack (a) b)\n", (2, 1)), ("(pickup a)\nstack a\n", (2, 1)),
                        ("(pickup a\n", (1, 1)), ("(pickup a))\n", (1, 11))]:
        exc = _error(parse_plan, text, "plan.txt")
        assert (exc.file, exc.line, exc.col) == ("plan.txt", *where), text


def test_problem_errors_fast_downward_would_reject_are_caught_here():
    domain = load_domain(CORPUS / "logistics_typed_domain.pddl")
    text = (CORPUS / "logistics_typed_p1.pddl").read_text()
    exc = _error(parse_problem, text.replace("z - city-place)", "z hub - city-place)"), domain, "p.pddl")
    assert (exc.line, exc.col, exc.message) == (3, 52, "object 'hub' is already a constant of the domain")
    roads = load_domain(CORPUS / "roads_costs_domain.pddl")
    text = (CORPUS / "roads_costs_p1.pddl").read_text().replace("(road-length a b) 1)", "(road-length a b) -1)")
    exc = _error(parse_problem, text, roads, "p.pddl")
    assert (exc.line, exc.col, exc.message) == (7, 26, "action costs must be non-negative, got -1")


@pytest.mark.parametrize("objects,col", [('"aaa a b c', 13), ('a "b" c', 15), ('a b"c', 16)])
def test_a_double_quote_is_a_located_error_not_part_of_a_name(objects, col):
    """PDDL has no strings: `(:objects "aaa a b c)` once declared an object named '"aaa' and the problem solved."""
    domain = load_domain(CORPUS / "blocks_axioms_domain.pddl")
    text = (CORPUS / "blocks_axioms_p3.pddl").read_text()
    assert "  (:objects a b c)" in text.splitlines()
    exc = _error(parse_problem, text.replace("(:objects a b c)", f"(:objects {objects})"), domain, "q.pddl")
    assert (exc.line, exc.col) == (3, col) and "PDDL has no quoted strings" in exc.message


def test_a_type_glued_to_its_dash_is_named_not_declared():
    """unified_planning's sailing domain writes `boat -object`: the :types list declared a type named '-object'."""
    text = "(define (domain d)\n  (:types boat -object)\n  (:predicates (saved ?b - boat)))"
    exc = _error(parse_domain, text, "d.pddl")
    assert (exc.line, exc.col) == (2, 16) and "'-object': a type needs a space after '-' (write '- object')" in exc.message


@pytest.mark.parametrize("pre", ["(<= (+ (count) 1) (limit))", "(> (count) 0)", "(= (count) 1)"])
def test_numeric_conditions_are_named_as_unsupported(pre):
    """unified_planning's counters domain: `(<= (+ (value ?c) 1) (max_int))` said "expected a term, got a list"."""
    text = f"(define (domain d)\n  (:functions (count) (limit))\n  (:action a :parameters () :precondition {pre} :effect ()))"
    exc = _error(parse_domain, text, "d.pddl")
    assert exc.line == 3 and "numeric condition" in exc.message and "is not supported" in exc.message


@pytest.mark.parametrize("section,what", [(":durative-action", "temporal PDDL 2.1"), (":process", "PDDL+"), (":event", "PDDL+")])
def test_temporal_and_pddl_plus_sections_are_named_as_unsupported(section, what):
    exc = _error(parse_domain, f"(define (domain d)\n  ({section} x :parameters ()))", "d.pddl")
    assert (exc.line, exc.col) == (2, 4) and exc.message == f"{section} is not supported ({what})"


def test_conflicting_values_of_a_numeric_fact_are_refused_a_repeat_is_not():
    """Fast Downward refuses `(= (c a b) 1) (= (c a b) 2)` ("conflicting assignment"); validate took the last one."""
    domain = load_domain(CORPUS / "roads_costs_domain.pddl")
    text = (CORPUS / "roads_costs_p1.pddl").read_text()
    same = text.replace("(= (total-cost) 0)", "(= (total-cost) 0) (= (road-length a b) 1.0)")
    assert parse_problem(same, domain, "q.pddl").init
    exc = _error(parse_problem, text.replace("(= (total-cost) 0)", "(= (road-length a b) 4)"), domain, "q.pddl")
    assert (exc.line, exc.col) == (8, 5) and exc.message == "conflicting values for (road-length a b): 1 and 4"
