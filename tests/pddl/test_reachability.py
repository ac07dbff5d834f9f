"""The delete-relaxed goal test (pddl/reachability.py): what it proves, what it must not, and that it never calls a
goal unreachable that Fast Downward's translator reaches (random ADL tasks, the PDDL corpus)."""

from __future__ import annotations

import dataclasses
import json
import random
import tempfile
from pathlib import Path

import pytest

from llmtamp.pddl import parse_domain, parse_problem
from llmtamp.pddl.files import load_domain, load_problem
from llmtamp.pddl.model import AddEffect, Atom, ForallEffect, Param
from llmtamp.pddl.reachability import goal_relaxed_reachable
from llmtamp.pddl.writer import write_domain, write_problem

CORPUS = Path(__file__).parent / "corpus"

_DOMAIN = """(define (domain d) (:requirements :adl :derived-predicates)
  (:types block - thing)
  (:predicates (p ?x) (q ?x) (r ?x ?y) (s) (d ?x) (blocked ?x))
  (:derived (d ?x) (and (q ?x) (r ?x ?x)))
  (:action a :parameters (?x - block) :precondition (and (p ?x) (not (blocked ?x))) :effect (q ?x))
  (:action b :parameters (?x ?y) :precondition (and (q ?x) (or (s) (blocked ?y)) (forall (?z) (p ?z)))
    :effect (r ?x ?y))
  (:action c :parameters () :precondition (exists (?x) (d ?x)) :effect (s))
  (:action e :parameters (?x - thing) :precondition (and) :effect (forall (?y) (when (s) (blocked ?y)))))"""


def _check(init: str, goal: str, objects: str = "o1 - block o2 - thing", **kw) -> bool | None:
    domain = parse_domain(_DOMAIN)
    problem = parse_problem(f"(define (problem t) (:domain d) (:objects {objects}) (:init {init}) (:goal {goal}))",
                            domain)
    return goal_relaxed_reachable(domain, problem, **kw)


def test_a_goal_no_action_can_add_is_unreachable():
    assert _check("(p o1)", "(q o2)") is False  # a takes blocks only, o2 is a thing
    assert _check("(p o2)", "(q o1)") is False  # o1 is a block but (p o1) is missing


def test_negation_disjunction_and_forall_are_taken_as_true():
    # a needs (not (blocked o1)) and b needs (or (s) ...) and (forall (?z) (p ?z)): all relaxed away
    assert _check("(p o1) (blocked o1)", "(r o1 o2)") is True


def test_derived_predicates_existentials_and_types_are_followed():
    # (r o1 o1) by b, then (d o1) by the axiom, then (s) by c's existential
    assert _check("(p o1)", "(s)") is True
    assert _check("", "(s)") is False
    # ?y of e's forall effect ranges over every object; parameter types are not checked (e would need a thing),
    # which only makes the test weaker than the translator's
    assert _check("", "(blocked o2)", objects="o2 - object") is True


def test_a_goal_of_negative_literals_only_counts_as_reachable():
    assert _check("", "(not (p o1))") is True


def test_a_repeated_variable_is_not_required_to_repeat():
    # Fast Downward's exploration reads (r ?x ?x) as (r ?x ?y) plus an equality it does not enforce, and reaches
    # (d o1) from (r o1 o2): so must this test, or it would prove what the translator does not
    domain = parse_domain("(define (domain e) (:requirements :derived-predicates) (:predicates (r ?x ?y) (d ?x)) "
                          "(:derived (d ?x) (r ?x ?x)))")
    problem = parse_problem("(define (problem t) (:domain e) (:objects o1 o2) (:init (r o1 o2)) (:goal (d o1)))",
                            domain)
    assert goal_relaxed_reachable(domain, problem) is True


def test_a_forall_effect_variable_shadowing_a_parameter_ranges_over_every_object():
    # the parser refuses the shadowing; a domain built in code (the engine builds its tasks) may still have it
    domain = parse_domain("""(define (domain f) (:predicates (p ?x) (q ?x))
      (:action a :parameters (?x) :precondition (p ?x) :effect (forall (?y) (q ?y))))""")
    shadowing = ForallEffect((Param("?x"),), AddEffect(Atom("q", ("?x",))))
    domain = dataclasses.replace(domain, actions=(dataclasses.replace(domain.actions[0], effect=shadowing),))
    problem = parse_problem("(define (problem t) (:domain f) (:objects o1 o2) (:init (p o1)) (:goal (q o2)))", domain)
    assert goal_relaxed_reachable(domain, problem) is True


def test_rules_that_cannot_matter_to_the_goal_are_not_explored():
    domain = parse_domain("""(define (domain j) (:predicates (p ?x) (q ?x) (junk ?x ?y ?z))
      (:action spam :parameters (?x ?y ?z) :precondition (and) :effect (junk ?x ?y ?z))
      (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))""")
    objects = " ".join(f"o{i}" for i in range(10))
    problem = parse_problem(f"(define (problem t) (:domain j) (:objects {objects}) (:init (p o1)) (:goal (q o1)))",
                            domain)
    assert goal_relaxed_reachable(domain, problem, budget=500) is True  # spam's 1000 facts are never made


def test_the_budget_bounds_the_work():
    assert _check("(p o1)", "(s)", budget=1) is None


_ATOMS = [("p", 1), ("q", 1), ("r", 2), ("s", 0), ("d", 1)]  # d: derived


def _random_formula(rng: random.Random, terms: list[str], depth: int, base_only: bool = False) -> str:
    kinds = ["atom"] * 4 + ([] if depth <= 0 else ["not", "and", "or", "imply", "exists", "forall"]) + ["eq"]
    kind = rng.choice(kinds)
    if kind == "atom":
        pred, arity = rng.choice(_ATOMS[:4] if base_only else _ATOMS)
        return f"({pred}{''.join(' ' + rng.choice(terms) for _ in range(arity))})"
    if kind == "eq":
        return f"(= {rng.choice(terms)} {rng.choice(terms)})"
    if kind == "not":
        return f"(not {_random_formula(rng, terms, depth - 1, base_only)})"
    if kind in ("and", "or"):
        parts = " ".join(_random_formula(rng, terms, depth - 1, base_only) for _ in range(rng.randint(1, 3)))
        return f"({kind} {parts})"
    if kind == "imply":
        return (f"(imply {_random_formula(rng, terms, depth - 1, base_only)} "
                f"{_random_formula(rng, terms, depth - 1, base_only)})")
    var = f"?v{depth}"
    typed = rng.choice(["", " - t1", " - t2"])
    return f"({kind} ({var}{typed}) {_random_formula(rng, terms + [var], depth - 1, base_only)})"


def _random_effect(rng: random.Random, terms: list[str]) -> str:
    parts = []
    for _ in range(rng.randint(1, 3)):
        pred, arity = rng.choice(_ATOMS[:4])
        atom = f"({pred}{''.join(' ' + rng.choice(terms) for _ in range(arity))})"
        kind = rng.choice(["add", "add", "del", "when", "forall"])
        if kind == "del":
            parts.append(f"(not {atom})")
        elif kind == "when":
            parts.append(f"(when {_random_formula(rng, terms, 1)} {atom})")
        elif kind == "forall":
            parts.append(f"(forall (?w) ({pred}{''.join(' ' + rng.choice(terms + ['?w']) for _ in range(arity))}))")
        else:
            parts.append(atom)
    return f"(and {' '.join(parts)})"


def _random_task(rng: random.Random) -> tuple[str, str]:
    actions = []
    for i in range(rng.randint(1, 4)):
        params = [f"?x{j}" for j in range(rng.randint(0, 2))]
        typed = " ".join(f"{p}{rng.choice(['', ' - t1', ' - t2'])}" for p in params)
        terms = params + ["c1"]
        actions.append(f"(:action a{i} :parameters ({typed}) :precondition {_random_formula(rng, terms, 2)} "
                       f":effect {_random_effect(rng, terms)})")
    domain = (f"(define (domain rnd) (:requirements :adl :derived-predicates) (:types t1 - object t2 - t1) (:constants c1 - t1) "
              f"(:predicates (p ?a) (q ?a) (r ?a ?b) (s) (d ?a)) "
              f"(:derived (d ?a) {_random_formula(rng, ['?a', 'c1'], 1, base_only=True)}) {' '.join(actions)})")
    objects = ["o1", "o2", "o3"]
    facts = []
    for _ in range(rng.randint(0, 4)):
        pred, arity = rng.choice(_ATOMS[:4])
        facts.append(f"({pred}{''.join(' ' + rng.choice(objects + ['c1']) for _ in range(arity))})")
    goal = " ".join(f"({pred}{''.join(' ' + rng.choice(objects + ['c1']) for _ in range(arity))})"
                    for pred, arity in rng.sample(_ATOMS, rng.randint(1, 2)))
    problem = (f"(define (problem t) (:domain rnd) (:objects o1 - t2 o2 - t1 o3) (:init {' '.join(facts)}) "
               f"(:goal (and {goal})))")
    return domain, problem


@pytest.fixture(scope="module")
def translator():
    from llmtamp.planners.translator import TranslatorWorker

    worker = TranslatorWorker(memory_limit_mb=2048)
    yield worker
    worker.close()


def _translator_says(translator, domain, problem) -> tuple[str, str]:
    with tempfile.TemporaryDirectory() as tmp:
        d, p = Path(tmp) / "domain.pddl", Path(tmp) / "problem.pddl"
        d.write_text(write_domain(domain))
        p.write_text(write_problem(problem))
        return translator.translate(d, p, Path(tmp) / "output.sas", timeout=30)


def test_it_never_proves_what_the_translator_reaches_on_random_adl_tasks(translator):
    from llmtamp.planners.fast_downward import fd_task

    proved = agreed = 0
    for seed in range(150):
        domain_text, problem_text = _random_task(random.Random(seed))
        domain = parse_domain(domain_text)
        fd_domain, fd_problem, _ = fd_task(domain, parse_problem(problem_text, domain))
        status, message = _translator_says(translator, fd_domain, fd_problem)
        assert status in ("ok", "unsolvable"), (seed, message)
        verdict = goal_relaxed_reachable(fd_domain, fd_problem)
        if verdict is False:
            assert status == "unsolvable" and "No relaxed solution" in message, (seed, domain_text, problem_text)
            proved += 1
        agreed += (verdict is False) == ("No relaxed solution" in message)
    assert proved >= 20  # the generator makes plenty of relaxed-unreachable goals
    assert agreed >= 100  # and the test proves most of what the translator proves


def test_it_finds_every_solvable_corpus_task_reachable():
    problems = json.loads((CORPUS / "index.json").read_text())["problems"]
    checked = 0
    for entry in problems:
        domain = load_domain(CORPUS / entry["domain"])
        problem = load_problem(CORPUS / entry["problem"], domain)
        verdict = goal_relaxed_reachable(domain, problem)
        if entry["solvable"]:
            assert verdict is not False, entry["problem"]
            checked += 1
    assert checked >= 10
