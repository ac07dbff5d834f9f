"""PDDL component: answer checking, the repair dialog, counting, carried refinement failures, time limit."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from llmtamp.llm import ScriptedModel
from llmtamp.llm_planners.grounding import Grounder
from llmtamp.llm_planners.pddl_planner import LlmTaskPlanner, check_plan_answer
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.pddl.parser import parse_domain, parse_problem

DOMAIN = """
(define (domain rooms)
  (:requirements :strips :negative-preconditions :derived-predicates)
  (:predicates (at ?r) (door ?a ?b) (locked ?a ?b) (key ?k) (has ?k) (keyat ?k ?r) (near ?r))
  (:derived (near ?r) (exists (?x) (and (at ?x) (door ?x ?r))))
  (:action go :parameters (?a ?b)
    :precondition (and (at ?a) (door ?a ?b) (not (locked ?a ?b)))
    :effect (and (at ?b) (not (at ?a))))
  (:action take :parameters (?k ?r)
    :precondition (and (at ?r) (keyat ?k ?r))
    :effect (and (has ?k) (not (keyat ?k ?r))))
  (:action unlock :parameters (?k ?a ?b)
    :precondition (and (has ?k) (at ?a) (locked ?a ?b))
    :effect (not (locked ?a ?b))))
"""
PROBLEM = """
(define (problem p) (:domain rooms) (:objects r1 r2 r3 #k0)
  (:init (at r1) (door r1 r2) (door r2 r3) (locked r2 r3) (keyat #k0 r2))
  (:goal (and (at r3) (has #k0))))
"""
PLAN = "--Plan--:\n(go r1 r2)\n(take #k0 r2)\n(unlock #k0 r2 r3)\n(go r2 r3)"


@pytest.fixture(scope="module")
def task():
    domain = parse_domain(DOMAIN)
    return domain, parse_problem(PROBLEM, domain)


@pytest.fixture(scope="module")
def ground(task):
    g = Grounder()
    status, actions = g.ground(*task, timeout=30)
    g.close()
    assert status == "ok"
    return actions


def test_ground_actions_come_from_the_translator(ground):
    assert "(go r1 r2)" in ground and "(take #k0 r2)" in ground
    assert "(go r3 r1)" not in ground  # no door: not relaxed reachable


def test_check_classifies_every_failure(task, ground):
    g = set(ground)
    ok = check_plan_answer("thinking...\n" + PLAN, g, *task)
    assert ok.kind == "ok" and ok.plan[1] == ("take", ("#k0", "r2")) and ok.cost == 4
    bad = check_plan_answer("--Plan--:\n(go r1 r2)\n(fly r2 r3)\n1. go r2 r3", g, *task)
    assert bad.kind == "invalid_action" and "(fly r2 r3)" in bad.feedback and "go r2 r3" in bad.feedback
    pre = check_plan_answer("--Plan--:\n(go r1 r2)\n(go r2 r3)", g, *task)
    assert pre.kind == "precondition" and "step 2" in pre.feedback and "(not (locked r2 r3))" in pre.feedback
    goal = check_plan_answer("--Plan--:\n(go r1 r2)\n(take #k0 r2)", g, *task)
    assert goal.kind == "goal" and "(at r3)" in goal.feedback and "(has #k0)" not in goal.feedback
    assert check_plan_answer("No plan exists.", g, *task).kind == "no_plan"


def test_dialog_repairs_in_the_same_chat_and_counts(task):
    answers = ["--Plan--:\n(teleport r1 r3)", "--Plan--:\n(go r1 r2)\n(go r2 r3)", PLAN]
    model = ScriptedModel({"pddl": answers})
    counters = FailureCounters()
    planner = LlmTaskPlanner(model, counters, seed=3)
    result = planner.solve(*task, time_limit=60)
    planner.close()
    assert result.outcome == "solved" and len(result.plan) == 4
    assert counters.pddl == {"invalid_action": 1, "precondition": 1, "goal": 0, "no_plan": 0}
    (chat,) = model.chats
    users = [t["user"] for t in chat.turns]
    assert len(users) == 3 and "Valid ground action instances" in users[0]
    assert "(at r3)\n(has #k0)" in users[0]  # the goal's literals, one per line
    assert "(teleport r1 r3)" in users[1] and "(not (locked r2 r3))" in users[2]
    assert "Domain: rooms" in chat.system and "(:derived (near ?r)" in chat.system and "--Plan--:" in chat.system
    assert chat.options.role == "pddl" and chat.options.seed == 3


def test_no_plan_and_exhausted_rounds_are_unsolvable(task):
    counters = FailureCounters()
    model = ScriptedModel({"pddl": ["The goal cannot be reached."] + ["--Plan--:\n(go r1 r2)"] * 2})
    planner = LlmTaskPlanner(model, counters, max_rounds=2)
    assert planner.solve(*task, time_limit=60).outcome == "unsolvable"
    assert counters.pddl["no_plan"] == 1
    assert planner.solve(*task, time_limit=60).outcome == "unsolvable"
    planner.close()
    assert counters.pddl["goal"] == 2 and len(model.chats) == 2  # a new chat per planning call


def test_refinement_failures_reach_the_next_call_once(task):
    model = ScriptedModel({"pddl": [PLAN, PLAN]})
    planner = LlmTaskPlanner(model, FailureCounters())
    planner.feedback("The plan could not be refined: stream sample-pose(b1 plate) found no valid values.")
    planner.solve(*task, time_limit=60)
    planner.solve(*task, time_limit=60)
    planner.close()
    first, second = (c.turns[0]["user"] for c in model.chats)
    assert "sample-pose(b1 plate) found no valid values" in first
    assert "found no valid values" not in second


def test_no_call_once_time_is_up(task):
    model = ScriptedModel({"pddl": [PLAN]})
    planner = LlmTaskPlanner(model, FailureCounters())
    assert planner.solve(*task, time_limit=0.0).outcome == "timeout"
    planner.close()
    assert model.ledger.llm_calls == 0


def test_tasks_without_reachable_actions_are_not_asked(task):
    domain = task[0]
    stuck = parse_problem("(define (problem q) (:domain rooms) (:objects r1 r2) (:init (at r1)) (:goal (at r2)))", domain)
    done = parse_problem("(define (problem q) (:domain rooms) (:objects r1 r2) (:init (at r1)) (:goal (at r1)))", domain)
    model = ScriptedModel({"pddl": []})
    planner = LlmTaskPlanner(model, FailureCounters())
    assert planner.solve(domain, stuck, time_limit=30).outcome == "unsolvable"
    result = planner.solve(domain, done, time_limit=30)
    planner.close()
    assert result.outcome == "solved" and result.plan == []
    assert model.ledger.llm_calls == 0


_lines = st.sampled_from(
    ["(go r1 r2)", "(take #k0 r2)", "(unlock #k0 r2 r3)", "(go r2 r3)", "((go r1 r2))", "(go r1)", "(fly)", "go r1 r2",
     "1. (go r1 r2)", "--Plan--:", "**--Plan--:**", "--Values--:", "()", "(", ")", "", "Note: thinking", "```"]
)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(_lines, st.text(max_size=12)), max_size=12))
def test_fuzz_answers_are_always_classified(task, ground, lines):
    verdict = check_plan_answer("\n".join(lines), set(ground), *task)
    assert verdict.kind in ("ok", "invalid_action", "precondition", "goal", "no_plan")
    assert verdict.kind in ("ok", "no_plan") or verdict.feedback
