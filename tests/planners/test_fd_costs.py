"""Costs for Fast Downward: exact integers pass unscaled, decimals and the reference's x1000 stay inside FD's int
range, reported costs are exact, and out-of-range costs are a named error instead of an overflowed search."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from llmtamp.errors import PlanningError
from llmtamp.pddl import parse_problem
from llmtamp.pddl.files import load_domain, load_problem
from llmtamp.pddl.validate import validate_plan
from llmtamp.planners import DEFAULT_SEARCH, FastDownwardPlanner
from llmtamp.planners.fast_downward import FD_MAX_COST, choose_cost_scale, fd_task
from llmtamp.planners.translator import fd_bin_dir

CORPUS = Path(__file__).parents[1] / "pddl" / "corpus"


def test_cost_scale_choice():
    assert choose_cost_scale([0.0, 1.0, 50.0]) == 1
    assert choose_cost_scale([0.5, 1.0]) == 1000
    assert choose_cost_scale([]) == 1
    assert choose_cost_scale([2.2e6], 1000) == 100  # the reference's x1000 would overflow: scaled less
    assert choose_cost_scale([2.2e6]) == 1
    assert choose_cost_scale([2.5e6 + 0.5]) == 100
    assert choose_cost_scale([float(FD_MAX_COST)]) == 1
    with pytest.raises(PlanningError, match="cost 3000000000 exceeds Fast Downward's integer range"):
        choose_cost_scale([3e9])


def test_fd_task_keeps_integer_costs_and_drops_refused_requirements():
    domain = load_domain(CORPUS / "cave_costs_domain.pddl")
    problem = load_problem(CORPUS / "cave_costs_large.pddl", domain)
    fd_domain, fd_problem, scale = fd_task(domain, problem)
    assert scale == 1 and fd_problem.init == problem.init and fd_domain.actions == domain.actions
    assert ":numeric-fluents" not in fd_domain.requirements and ":action-costs" in fd_domain.requirements
    _, fd_problem, scale = fd_task(domain, problem, 1000)
    assert scale == 100 and 220000000.0 in {f.value for f in fd_problem.init if hasattr(f, "value")}


@pytest.mark.parametrize("cost_scale", [None, 1000])
def test_large_costs_are_optimal_and_exact(cost_scale):
    domain = load_domain(CORPUS / "cave_costs_domain.pddl")
    problem = load_problem(CORPUS / "cave_costs_large.pddl", domain)
    fd = FastDownwardPlanner(search="astar(lmcut(), bound={bound})", cost_scale=cost_scale)
    try:
        result = fd.solve(domain, problem, time_limit=30)
        assert (result.outcome, result.cost) == ("solved", 4350006.0), result.message
        assert validate_plan(domain, problem, result.plan).cost == 4350006.0
        assert fd.solve(domain, problem, time_limit=30, max_cost=4350006).outcome == "unsolvable"
        assert fd.solve(domain, problem, time_limit=30, max_cost=4350006.5).cost == 4350006.0
    finally:
        fd.close()


def test_a_cost_beyond_fds_range_is_an_error_naming_it():
    domain = load_domain(CORPUS / "cave_costs_domain.pddl")
    text = (CORPUS / "cave_costs_large.pddl").read_text().replace("2150001)", "3000000000)")
    problem = parse_problem(text, domain)
    fd = FastDownwardPlanner(cost_scale=None)
    try:
        result = fd.solve(domain, problem, time_limit=30)
    finally:
        fd.close()
    assert result.outcome == "error" and "cost 3000000000 exceeds Fast Downward's integer range" in result.message


def test_decimal_costs_report_the_exact_sum():
    domain = load_domain(CORPUS / "roads_costs_domain.pddl")
    text = (CORPUS / "roads_costs_p2.pddl").read_text().replace("1.5)", "1.0001)")
    problem = parse_problem(text, domain)  # 1.0001 rounds up to 1.001 for FD; the reported cost is the true one
    fd = FastDownwardPlanner(cost_scale=None)
    try:
        result = fd.solve(domain, problem, time_limit=30)
    finally:
        fd.close()
    assert result.solved
    assert result.cost == validate_plan(domain, problem, result.plan).cost


def test_exact_costs_give_fast_downwards_own_search_on_the_file(tmp_path):
    """With integer costs `plan` hands FD the task FD reads from the original file: the default search finds the
    same plan as FD's driver on the original (the search is deterministic)."""
    entry = ("roads_costs_domain.pddl", "roads_costs_p1.pddl")
    domain = load_domain(CORPUS / entry[0])
    problem = load_problem(CORPUS / entry[1], domain)
    fd = FastDownwardPlanner(cost_scale=None)
    try:
        ours = fd.solve(domain, problem, time_limit=30)
    finally:
        fd.close()
    driver = fd_bin_dir().parents[2] / "fast-downward.py"
    search = DEFAULT_SEARCH.replace("{bound}", "infinity")
    subprocess.run([sys.executable, str(driver), str(CORPUS / entry[0]), str(CORPUS / entry[1]), "--search", search],
                   cwd=tmp_path, capture_output=True, check=True, timeout=120)
    theirs = [line.strip("()\n").split() for line in (tmp_path / "sas_plan").read_text().splitlines()
              if not line.startswith(";")]
    assert [[name, *args] for name, args in ours.plan] == theirs
    assert ours.cost == validate_plan(domain, problem, ours.plan).cost


PLACE_DOMAIN = """(define (domain place) (:requirements :strips :universal-preconditions)
  (:predicates (kin ?b ?p) (holding ?b) (at ?b ?p) (pose ?b ?p) (cfree ?b ?p ?b2 ?p2) (robot ?r) (placed ?b))
  (:action place :parameters (?r ?b ?p)
    :precondition (and (robot ?r) (kin ?b ?p) (holding ?b)
                       (forall (?b2 ?p2) (imply (and (pose ?b2 ?p2) (at ?b2 ?p2)) (cfree ?b ?p ?b2 ?p2))))
    :effect (and (at ?b ?p) (placed ?b) (not (holding ?b)))))"""


def _place_problem(domain, cfree: str):
    junk = " ".join(f"x{i}" for i in range(40))
    return parse_problem(f"""(define (problem p) (:domain place) (:objects r a c p1 p2 pc {junk})
      (:init (robot r) (holding a) (kin a p1) (kin a p2) (pose c pc) (at c pc) (pose a p1) (pose a p2) {cfree})
      (:goal (placed a)))""", domain)


def test_forall_preconditions_reach_fd_guarded_by_the_actions_own_atoms():
    from llmtamp.pddl import parse_domain

    domain = parse_domain(PLACE_DOMAIN)
    fd_domain, _, _ = fd_task(domain, _place_problem(domain, ""))
    forall = fd_domain.actions[0].precondition.parts[3]
    assert [str(g) for g in forall.body.cond.parts[:2]] == ["(kin ?b ?p)", "(holding ?b)"]  # not (robot ?r)
    planner = FastDownwardPlanner()
    try:
        assert planner.solve(domain, _place_problem(domain, "(cfree a p1 a p1)")).outcome == "unsolvable"
        problem = _place_problem(domain, "(cfree a p2 c pc)")
        result = planner.solve(domain, problem)
        assert result.plan == [("place", ("r", "a", "p2"))]
        assert validate_plan(domain, problem, result.plan).valid
    finally:
        planner.close()


def test_forall_guard_looks_through_nested_conjunctions():
    # BILEVEL's failure constraints wrap a precondition in another `and`: the forall is still a conjunct
    import dataclasses

    from llmtamp.pddl import parse_domain
    from llmtamp.pddl.model import And, Forall

    domain = parse_domain(PLACE_DOMAIN)
    action = domain.actions[0]
    pre = action.precondition
    nested = And((And(pre.parts[:2]), And(pre.parts[2:])))
    wrapped = dataclasses.replace(domain, actions=(dataclasses.replace(action, precondition=nested),))
    fd_domain, _, _ = fd_task(wrapped, _place_problem(wrapped, ""))
    forall = [p for p in fd_domain.actions[0].precondition.parts if isinstance(p, Forall)]
    assert len(forall) == 1
    assert [str(g) for g in forall[0].body.cond.parts[:2]] == ["(kin ?b ?p)", "(holding ?b)"]


ROADMAP_DOMAIN = """
(define (domain roadmap)
  (:requirements :strips :action-costs)
  (:predicates (Link ?a ?b) (At ?a) (Fuel ?a))
  (:functions (Gap ?a ?b) (Refill ?a) (total-cost))
  (:action go
    :parameters (?a ?b)
    :precondition (and (At ?a) (Link ?a ?b))
    :effect (and (At ?b) (not (At ?a)) (increase (total-cost) (Gap ?a ?b))))
  (:action refill
    :parameters (?a)
    :precondition (At ?a)
    :effect (and (Fuel ?a) (increase (total-cost) (Refill ?a)))))
"""

ROADMAP_PROBLEM = """
(define (problem p) (:domain roadmap)
  (:objects a b c)
  (:init (At a) (Link a b) (Link b c)
         (= (Gap a b) 1) (= (Gap b c) 2) (= (Gap a c) 0.5) (= (Gap c a) 3)
         (= (Refill a) 1) (= (Refill b) 1) (= (Refill c) 1) (= (total-cost) 0))
  (:goal (and (At c) (Fuel c)))
  (:metric minimize (total-cost)))
"""


def test_fd_task_leaves_out_the_costs_no_ground_action_can_read():
    """(Gap a c) and (Gap c a) belong to no (Link ..) of the init, so no ground `go` reads them; the cost scale
    (0.5 among the values) is chosen with them, and every (Refill ..) stays: `refill` has no static atom over ?a."""
    from llmtamp.pddl import NumericFact, parse_domain

    domain = parse_domain(ROADMAP_DOMAIN)
    problem = parse_problem(ROADMAP_PROBLEM, domain)
    _, fd_problem, scale = fd_task(domain, problem)
    costs = {(f.term.name,) + f.term.args: f.value for f in fd_problem.init if isinstance(f, NumericFact)}
    assert scale == 1000
    assert costs == {("gap", "a", "b"): 1000, ("gap", "b", "c"): 2000, ("refill", "a"): 1000,
                     ("refill", "b"): 1000, ("refill", "c"): 1000, ("total-cost",): 0}
    fd = FastDownwardPlanner()
    try:
        result = fd.solve(domain, problem, time_limit=30)
        assert result.outcome == "solved" and result.cost == 4.0
        assert validate_plan(domain, problem, result.plan).cost == 4.0
    finally:
        fd.close()
