"""The validator on hand-checked plans: each failure names the right step and exactly the false literals."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from llmtamp.pddl import NumericFact, parse_domain, parse_problem
from llmtamp.pddl.files import load_domain, load_problem
from llmtamp.pddl.validate import parse_plan, validate_plan

CORPUS = Path(__file__).parent / "corpus"


def _load(name: str, problem: str):
    domain = load_domain(CORPUS / f"{name}_domain.pddl")
    return domain, load_problem(CORPUS / f"{name}_{problem}.pddl", domain)


def _check(domain, problem, plan_text: str):
    return validate_plan(domain, problem, parse_plan(plan_text))


BLOCKS_P3 = ["(unstack c a)", "(putdown c)", "(pickup b)", "(stack b c)", "(pickup a)", "(stack a b)"]


def _blocks(steps: list[str]):
    domain, problem = _load("blocks_axioms", "p3")
    return _check(domain, problem, "\n".join(steps))


def test_valid_plan_costs_its_length_without_a_metric():
    result = _blocks(BLOCKS_P3)
    assert (result.valid, result.cost, result.reason, result.failed_step) == (True, 6.0, "ok", None)


@pytest.mark.parametrize(
    "steps,step,unsatisfied",
    [
        (BLOCKS_P3[1:], 0, ["(holding c)"]),  # dropped first step
        (BLOCKS_P3[:1] + BLOCKS_P3[2:], 1, ["(handempty)"]),  # dropped putdown: the hand is still full
        (BLOCKS_P3[:2] + [BLOCKS_P3[3], BLOCKS_P3[2]] + BLOCKS_P3[4:], 2, ["(holding b)"]),  # swapped steps
        (BLOCKS_P3[:4] + ["(pickup c)"] + BLOCKS_P3[5:], 4, ["(clear c)"]),  # derived: b is on c
        (BLOCKS_P3[:5] + ["(stack a c)"], 5, ["(clear c)"]),  # wrong argument
        (BLOCKS_P3[:5] + ["(stack a a)"], 5, ["(clear a)", "(not (= a a))"]),  # equality, and all false conjuncts
        (["(unstack a c)"], 0, ["(on a c)", "(clear a)"]),
    ],
)
def test_mutated_blocks_plans_name_step_and_literals(steps, step, unsatisfied):
    result = _blocks(steps)
    assert (result.valid, result.reason, result.failed_step) == (False, "precondition", step)
    assert result.unsatisfied == unsatisfied
    assert result.cost is None
    assert result.message.startswith(f"step {step + 1} {steps[step]}: unsatisfied precondition")


def test_goal_failure_lists_the_false_goal_literals_not_a_compiled_axiom():
    result = _blocks(BLOCKS_P3[:-1])
    assert (result.valid, result.reason, result.failed_step, result.unsatisfied) == (False, "goal", None, ["(on a b)"])
    result = _blocks([])
    assert result.unsatisfied == ["(on a b)", "(on b c)"]


@pytest.mark.parametrize(
    "step,reason,fragment",
    [("(fly a)", "unknown_action", "unknown action 'fly'"), ("(pickup a b)", "bad_arguments", "takes 1 arguments"),
     ("(pickup zz)", "bad_arguments", "unknown object 'zz'")],
)
def test_malformed_steps(step, reason, fragment):
    result = _blocks(BLOCKS_P3[:2] + [step])
    assert (result.valid, result.reason, result.failed_step) == (False, reason, 2)
    assert fragment in result.message


def test_costs_come_from_numeric_facts_and_constants():
    domain, problem = _load("roads_costs", "p1")
    assert _check(domain, problem, "(refuel a)\n(drive a b)\n(drive b c)\n(drive c d)").cost == 8.0
    assert _check(domain, problem, "(refuel a)\n(long-haul a b)\n(drive b c)\n(drive c d)").cost == 57.0
    assert _check(domain, problem, "(long-haul a d)").cost == 50.0
    result = _check(domain, problem, "(drive a b)")
    assert (result.failed_step, result.unsatisfied) == (0, ["(fueled)"])
    result = _check(domain, problem, "(refuel a)\n(refuel a)")
    assert (result.failed_step, result.unsatisfied) == (1, ["(not (fueled))"])
    no_length = dataclasses.replace(problem, init=tuple(
        f for f in problem.init if not (isinstance(f, NumericFact) and f.term.args == ("b", "c"))))
    result = _check(domain, no_length, "(refuel a)\n(drive a b)\n(drive b c)")
    assert (result.valid, result.reason, result.failed_step, result.unsatisfied) == (
        False, "undefined_cost", 2, ["(road-length b c)"])


def test_without_a_metric_costs_are_not_read_so_a_missing_value_is_no_failure():
    """Fast Downward ignores action costs when the problem has no :metric, and `llmtamp plan` solved such a
    problem; validate then refused the plan it printed: "no value for (road-length b c)"."""
    domain, problem = _load("roads_costs", "p1")
    no_length = dataclasses.replace(problem, metric=None, init=tuple(
        f for f in problem.init if not (isinstance(f, NumericFact) and f.term.args == ("b", "c"))))
    result = _check(domain, no_length, "(refuel a)\n(drive a b)\n(drive b c)\n(drive c d)")
    assert (result.valid, result.cost) == (True, 4.0)


def test_fractional_costs_add_up_exactly():
    domain, problem = _load("roads_costs", "p2")
    result = _check(domain, problem, "(long-haul a b)\n(refuel b)\n(drive b c)\n(drive c d)\n(drive d e)")
    assert result.valid and result.cost == 50 + 2 + 2.25 + 1 + 0.5


def test_typing_of_arguments_and_quantifiers():
    domain, problem = _load("logistics_typed", "p1")
    result = _check(domain, problem, "(drive p1 x hub)")
    assert (result.reason, result.failed_step) == ("bad_arguments", 0) and "p1 is not a truck" in result.message
    assert _check(domain, problem, "(drive t1 x hub)\n(hub-sort t1)").reason == "goal"  # constant of a subtype
    result = _check(domain, problem, "(load p1 t1 x)\n(drive t1 x hub)\n(hub-sort t1)")
    assert (result.failed_step, result.unsatisfied) == (2, ["(forall (?pkg - package) (not (in ?pkg t1)))"])


TYPED_QUANTIFIERS = """(define (domain paint)
  (:requirements :typing :universal-preconditions :existential-preconditions :derived-predicates)
  (:types box ball - object)
  (:predicates (painted ?x) (done) (has-ball-on ?x - box) (on ?x ?y))
  (:derived (has-ball-on ?b - box) (exists (?x - ball) (on ?x ?b)))
  (:action finish :parameters ()
    :precondition (and (forall (?b - box) (painted ?b)) (exists (?x - ball) (painted ?x)))
    :effect (done)))"""


def test_quantifiers_and_axiom_parameters_range_over_their_type_only():
    domain = parse_domain(TYPED_QUANTIFIERS)
    text = """(define (problem p) (:domain paint) (:objects b1 b2 - box r - ball o)
      (:init (painted b1) (painted b2) (on r b1) (on o b2) (on r o)) (:goal (and (done) {goal})))"""
    ok = parse_problem(text.format(goal="(has-ball-on b1) (not (has-ball-on b2))"), domain)
    result = validate_plan(domain, ok, [("finish", ())])
    assert (result.reason, result.unsatisfied) == ("precondition", ["(exists (?x - ball) (painted ?x))"])
    painted = dataclasses.replace(ok, init=ok.init + (parse_problem(text.format(goal=""), domain).init[0],))
    assert validate_plan(domain, painted, [("finish", ())]).reason == "precondition"
    ball = parse_problem(text.format(goal="(has-ball-on b1) (not (has-ball-on b2))").replace(
        "(painted b2)", "(painted b2) (painted r)"), domain)
    assert validate_plan(domain, ball, [("finish", ())]).valid  # unpainted untyped o is not a box
    not_a_box = parse_problem(text.format(goal="(not (has-ball-on o))").replace("(painted b2)", "(painted b2) (painted r)"),
                              domain)
    assert validate_plan(domain, not_a_box, [("finish", ())]).valid  # (on r o), but o is not a box
    bad_goal = parse_problem(text.format(goal="(has-ball-on b2)").replace("(painted b2)", "(painted b2) (painted r)"),
                             domain)
    assert validate_plan(domain, bad_goal, [("finish", ())]).unsatisfied == ["(has-ball-on b2)"]


def test_sibling_existentials_over_the_same_variable_are_independent():
    domain = parse_domain("""(define (domain rel) (:requirements :derived-predicates)
      (:predicates (r ?x ?y) (rel ?x ?y))
      (:derived (rel ?x ?y) (and (exists (?z) (r ?x ?z)) (exists (?z) (r ?z ?y)))))""")
    problem = parse_problem("""(define (problem q) (:domain rel) (:objects a b c d)
      (:init (r a b) (r c d)) (:goal (and (rel a d) (rel c b) (not (rel b a)))))""", domain)
    assert validate_plan(domain, problem, []).valid


BRIEFCASE_PLAN = ["(put-in book home)", "(move home office)", "(take-out book)", "(put-in key1 office)",
                  "(move office vault)", "(put-in gold vault)", "(move vault office)", "(take-out gold)",
                  "(move office home)"]


def test_conditional_effects_move_the_contents():
    domain, problem = _load("briefcase_adl", "p1")
    assert _check(domain, problem, "\n".join(BRIEFCASE_PLAN)).valid
    moved = parse_problem((CORPUS / "briefcase_adl_p1.pddl").read_text().replace(
        "(:goal (and", "(:goal (and (at key1 home) (not (at key1 office)) (at book office)"), domain)
    assert _check(domain, moved, "\n".join(BRIEFCASE_PLAN)).valid  # the key rode home in the briefcase
    left = BRIEFCASE_PLAN[:7] + ["(move office home)"]  # gold never taken out: it rode home too
    result = _check(domain, problem, "\n".join(left))
    assert (result.reason, result.unsatisfied) == ("goal", ["(forall (?o) (imply (heavy ?o) (at ?o office)))"])


@pytest.mark.parametrize(
    "steps,step,unsatisfied",
    [
        (BRIEFCASE_PLAN[:2] + BRIEFCASE_PLAN[3:], 4,  # book still inside: heavy gold cannot go in
         ["(imply (heavy gold) (forall (?p) (not (and (in ?p) (heavy ?p)))))"]),
        (BRIEFCASE_PLAN[:3] + BRIEFCASE_PLAN[4:], 3,  # no key on board: the locked vault is closed
         ["(imply (locked vault) (exists (?k) (and (key ?k) (in ?k))))"]),
        (["(move home vault)"], 0, ["(or (road home vault) (road vault home))",
                                    "(imply (locked vault) (exists (?k) (and (key ?k) (in ?k))))"]),
        (["(move home home)"], 0, ["(not (= home home))", "(or (road home home) (road home home))"]),
        (BRIEFCASE_PLAN[:1] + ["(put-in book home)"], 1,
         ["(not (in book))", "(imply (heavy book) (forall (?p) (not (and (in ?p) (heavy ?p)))))"]),
    ],
)
def test_mutated_adl_plans_name_step_and_literals(steps, step, unsatisfied):
    domain, problem = _load("briefcase_adl", "p1")
    result = _check(domain, problem, "\n".join(steps))
    assert (result.valid, result.reason, result.failed_step, result.unsatisfied) == (
        False, "precondition", step, unsatisfied)


def test_negative_goal():
    domain, problem = _load("briefcase_adl", "p1")
    result = _check(domain, problem, "\n".join(BRIEFCASE_PLAN[:-1] + ["(put-in book office)"]))
    assert (result.reason, result.unsatisfied) == ("goal", ["(at-b home)", "(not (in book))"])


COLLISION_FREE = """(define (domain place) (:requirements :typing :universal-preconditions)
  (:types block - object)
  (:predicates (pose ?b ?p) (at ?b ?p) (cfree ?b ?p ?b2 ?p2))
  (:action place :parameters (?b - block ?p)
    :precondition (forall (?b2 - block ?p2) (imply (and (pose ?b2 ?p2) (at ?b2 ?p2)) (cfree ?b ?p ?b2 ?p2)))
    :effect (at ?b ?p)))"""


def _place_evaluator(n_objects: int, facts):
    from llmtamp.pddl.model import Param
    from llmtamp.pddl.semantics import Evaluator, Universe

    domain = parse_domain(COLLISION_FREE)
    objects = [Param("a", "block"), Param("c", "block"), Param("o", "object")]
    objects += [Param(f"x{i}", "object") for i in range(n_objects)]
    return domain, Evaluator(domain, Universe(domain, objects), facts)


def test_forall_imply_agrees_with_enumerating_every_tuple():
    import random

    rng = random.Random(3)
    names = ["a", "c", "o", "x0", "x1"]
    for _ in range(200):
        facts = {(pred, *rng.choices(names, k=arity)) for pred, arity in (("pose", 2), ("at", 2), ("cfree", 4))
                 for _ in range(rng.randrange(6))}
        domain, ev = _place_evaluator(2, facts)
        forall = domain.actions[0].precondition
        binding = {"?b": rng.choice(names), "?p": rng.choice(names)}
        every = all(ev.holds(forall.body, nb) for nb in ev._enumerate(forall.params, binding))
        assert ev.holds(forall, binding) == every, (facts, binding)


def _count_holds(ev) -> list[int]:
    """Count `ev.holds` calls (recursive ones included) in the returned one-element list."""
    calls = [0]
    holds = ev.holds

    def counting(f, b=None):
        calls[0] += 1
        return holds(f, b)

    ev.holds = counting
    return calls


def test_forall_imply_visits_only_the_tuples_its_condition_holds_for():
    facts = {("pose", "a", "x1"), ("at", "a", "x1"), ("pose", "c", "x2"), ("at", "c", "x2"),
             ("cfree", "c", "x3", "a", "x1")}
    domain, ev = _place_evaluator(400, facts)  # 403 x 403 candidate (?b2 ?p2) pairs, 2 of them blocks at poses
    calls = _count_holds(ev)
    forall = domain.actions[0].precondition
    assert not ev.holds(forall, {"?b": "c", "?p": "x3"})  # (cfree c x3 c x2) is missing
    facts.add(("cfree", "c", "x3", "c", "x2"))
    domain, ev2 = _place_evaluator(400, facts)
    assert ev2.holds(forall, {"?b": "c", "?p": "x3"})
    assert calls[0] < 50  # enumerating every (?b2 ?p2) pair evaluated the implication ~160k times


def test_explaining_a_true_forall_imply_lists_the_guarded_tuples_in_enumeration_order():
    import random

    rng = random.Random(5)
    names = ["a", "c", "o", "x0", "x1"]
    for _ in range(200):
        facts = {(pred, *rng.choices(names, k=arity)) for pred, arity in (("pose", 2), ("at", 2)) for _ in range(4)}
        binding = {"?b": rng.choice(names), "?p": rng.choice(names)}
        # cfree for every guarded pair but a random few: the forall is true or false as it falls
        facts |= {("cfree", binding["?b"], binding["?p"], b2, p2) for _, b2, p2 in
                  [f for f in facts if f[0] == "pose"] if rng.random() < 0.9}
        domain, ev = _place_evaluator(2, facts)
        forall = domain.actions[0].precondition
        if not ev.holds(forall, binding):
            continue
        expected = [lit for nb in ev._enumerate(forall.params, binding) if ev.holds(forall.body.cond, nb)
                    for lit in ev.explain(forall.body.then, nb)]
        assert ev.explain(forall, binding) == expected, (facts, binding)


def test_explaining_a_true_forall_imply_visits_only_the_guarded_tuples():
    facts = {("pose", "a", "x1"), ("at", "a", "x1"), ("cfree", "c", "x3", "a", "x1")}
    domain, ev = _place_evaluator(400, facts)  # 403 x 403 candidate (?b2 ?p2) pairs, 1 of them a block at a pose
    calls = _count_holds(ev)
    forall = domain.actions[0].precondition
    assert ev.explain(forall, {"?b": "c", "?p": "x3"}) == [(("cfree", "c", "x3", "a", "x1"), True)]
    assert calls[0] < 50  # explaining every (?b2 ?p2) pair's implication evaluated ~160k formulas
