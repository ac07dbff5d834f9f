"""The one effect iterator and the one formula walker."""

from __future__ import annotations

from pathlib import Path

from llmtamp.pddl import AddEffect, Atom, DelEffect, Increase, Not, parse_domain
from llmtamp.pddl.model import AndEffect, When
from llmtamp.pddl.files import load_domain
from llmtamp.pddl.walk import effect_leaves, effect_nodes, formula_nodes, map_effect

CORPUS = Path(__file__).parent / "corpus"


def test_effect_leaves_carry_their_conditions_and_quantified_variables():
    d = parse_domain("""(define (domain w) (:requirements :adl :action-costs)
      (:predicates (p ?x) (q ?x) (r))
      (:functions (total-cost))
      (:action a :parameters (?y)
        :effect (and (r) (forall (?x) (when (p ?x) (and (not (q ?x)) (when (r) (q ?y)))))
                     (increase (total-cost) 2))))""")
    leaves = [(type(leaf).__name__, str(getattr(leaf, "atom", "")), [str(c) for c in conds], [p.name for p in params])
              for leaf, conds, params in effect_leaves(d.actions[0].effect)]
    assert leaves == [
        ("AddEffect", "(r)", [], []),
        ("DelEffect", "(q ?x)", ["(p ?x)"], ["?x"]),
        ("AddEffect", "(q ?y)", ["(p ?x)", "(r)"], ["?x"]),
        ("Increase", "", [], []),
    ]
    assert {type(leaf) for leaf, _, _ in effect_leaves(d.actions[0].effect)} == {AddEffect, DelEffect, Increase}


def test_formula_nodes_know_their_polarity():
    d = load_domain(CORPUS / "briefcase_adl_domain.pddl")
    for action in d.actions:
        for node, negated in formula_nodes(action.precondition):
            if isinstance(node, Not):
                inner = next(formula_nodes(node.arg, not negated))
                assert inner == (node.arg, not negated)
    f = parse_domain("(define (domain i) (:predicates (a) (b)) (:action x :parameters ()"
                     " :precondition (imply (a) (not (b))) :effect (a)))").actions[0].precondition
    assert [(str(n), neg) for n, neg in formula_nodes(f) if isinstance(n, Atom)] == [("(a)", True), ("(b)", True)]


def test_effect_nodes_visit_every_node_pre_order_even_an_empty_when():
    d = parse_domain("""(define (domain w) (:requirements :adl)
      (:predicates (p ?x) (q ?x) (r))
      (:action a :parameters (?y) :effect (and (when (r) (and)) (forall (?x) (not (q ?x))))))""")
    kinds = [type(e).__name__ for e in effect_nodes(d.actions[0].effect)]
    assert kinds == ["AndEffect", "When", "AndEffect", "ForallEffect", "DelEffect"]


def test_map_effect_keeps_the_structure_and_rewrites_increases_and_conditions():
    d = parse_domain("""(define (domain w) (:requirements :adl :action-costs)
      (:predicates (p ?x) (q ?x) (r))
      (:functions (total-cost))
      (:action a :parameters (?y)
        :effect (and (forall (?x) (when (p ?x) (q ?x))) (increase (total-cost) 2))))""")
    effect = d.actions[0].effect
    same = map_effect(effect)
    assert same == effect
    mapped = map_effect(effect, increase=lambda e: AndEffect(()), condition=lambda c: Not(c))
    assert [type(e).__name__ for e in effect_nodes(mapped)] == ["AndEffect", "ForallEffect", "When", "AddEffect", "AndEffect"]
    when = next(e for e in effect_nodes(mapped) if isinstance(e, When))
    assert when.cond == Not(Atom("p", ("?x",)))
