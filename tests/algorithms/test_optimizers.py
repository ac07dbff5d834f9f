"""`:optimizer` run end to end: a plan's components combined into one procedure call (HiGHS through
llmtamp.streams.milp), infeasible combinations kept out of later plans, INCREMENTAL refused by name."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from llmtamp import solve
from llmtamp.errors import ConfigError
from llmtamp.streams.milp import Lin, LinearModel, OptimizerOutput, is_parameter

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from pddlstream_replay import replay  # noqa: E402

# Fill a tank to a target from jugs (a jug's value is its capacity), each jug poured at most once; a pour costs
# the amount poured. Shaped as PDDLStream's cashpoint/optimizer: the amounts and levels are the optimizer's.
DOMAIN = """
(define (domain tank)
  (:predicates (jug ?j) (unused ?j) (draw ?j ?a) (at ?l) (fill ?l1 ?a ?l2) (target ?t) (atleast ?l ?t) (done)
               (level ?l) (quantity ?a) (out ?a ?l))
  (:functions (amount ?a))
  (:action pour
    :parameters (?j ?a ?l1 ?l2)
    :precondition (and (jug ?j) (unused ?j) (draw ?j ?a) (at ?l1) (fill ?l1 ?a ?l2))
    :effect (and (at ?l2) (not (at ?l1)) (not (unused ?j)) (increase (total-cost) (amount ?a))))
  (:action finish
    :parameters (?l ?t)
    :precondition (and (at ?l) (target ?t) (atleast ?l ?t))
    :effect (done)))
"""

STREAMS = """
(define (stream tank)
  (:function (amount ?a) (quantity ?a))
  (:optimizer lp
    (:variables (?a ?l2)
      :inputs (?j)
      :domain (jug ?j)
      :graph (and (draw ?j ?a) (quantity ?a) (level ?l2) (out ?a ?l2)))
    (:constraint (fill ?l1 ?a ?l2)
      :necessary (and (level ?l1) (out ?a ?l2)))
    (:constraint (atleast ?l ?t)
      :necessary (and (level ?l) (target ?t)))
    (:objective amount)))
"""

INIT = [("jug", 4), ("jug", 7), ("unused", 4), ("unused", 7), ("level", 0), ("at", 0), ("target", 10)]


def tank_procedure(calls: list | None = None):
    """The tank's model: integer amounts within each jug's capacity, fill = sum, atleast = >=, minimise amounts."""
    def fn(outputs, facts, hint=None):
        if calls is not None:
            calls.append((list(outputs), list(facts)))
        model = LinearModel()

        def term(x):
            return model.var(x, lb=0, integer=True) if is_parameter(x) else x

        costs = []
        for index, fact in enumerate(facts):
            if fact[0] == "minimize":
                costs.append(term(fact[1][1]))
            elif fact[0] == "draw":
                model.add(Lin.of(term(fact[2])) <= fact[1], tag=index)
                model.add(Lin.of(term(fact[2])) >= 1, tag=index)
            elif fact[0] == "fill":
                l1, a, l2 = map(term, fact[1:])
                model.add(Lin.of(l1) + a == l2, tag=index)
            elif fact[0] == "atleast":
                level, target = map(term, fact[1:])
                model.add(Lin.of(level) >= target, tag=index)
        model.minimize(costs)
        solution = model.solve()
        if solution is None:
            return OptimizerOutput()
        return OptimizerOutput([tuple(solution[o] for o in outputs)])
    return fn


def problem(procedure):
    return DOMAIN, {}, STREAMS, {"lp": procedure, "amount": lambda a: a}, INIT, ("done",)


def events_of(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def check_tank_plan(plan):
    """The plan in the tank's own arithmetic, independent of the solver: levels add up, within capacities."""
    level, used = 0, set()
    for name, args in plan[:-1]:
        assert name == "pour"
        j, a, l1, l2 = args
        assert j not in used and 1 <= a <= j and l1 == level and l2 == l1 + a
        used.add(j)
        level = l2
    assert plan[-1] == ("finish", (level, 10)) and level >= 10


@pytest.mark.parametrize("algorithm", ["adaptive", "focused", "bilevel"])
def test_a_plan_needing_two_pours_is_found_after_the_infeasible_combinations(algorithm, tmp_path):
    calls: list = []
    s = solve(problem(tank_procedure(calls)), algorithm=algorithm, max_time=60, event_log=tmp_path / "e.jsonl")
    assert s.solved, s.reason
    check_tank_plan(s.plan)
    checked = replay(problem(tank_procedure()), s.plan, s.certificate)  # the optimizer's facts by its procedure
    assert checked.valid and not checked.notes, (checked.message, checked.notes)
    assert checked.cost == pytest.approx(10)
    # one pour of 4 claimed to fill the tank to 11: the procedure rejects the claimed (fill 0 4 11)
    wrong = replay(problem(tank_procedure()), [("pour", (4, 4, 0, 11)), ("finish", (11, 10))],
                   [("draw", 4, 4), ("quantity", 4), ("level", 11), ("out", 4, 11), ("fill", 0, 4, 11),
                    ("atleast", 11, 10)])
    assert not wrong.valid and any("optimizer lp rejects" in n for n in wrong.notes)
    assert len(s.plan) == 3 and s.cost == pytest.approx(10)  # the optimizer minimised the amounts: 10 in all
    blocked = [e for e in events_of(tmp_path / "e.jsonl") if e["event"] == "optimizer_infeasible"]
    assert blocked and all("blocked" in e for e in blocked)  # (atleast 0 10), one pour of 4, one pour of 7, ...
    outputs, facts = calls[-1]  # the successful call: one cluster with both pours' variables and the objective
    assert outputs == ["?o0", "?o1", "?o2", "?o3"]
    assert sum(f[0] == "minimize" for f in facts) == 2 and ("target", 10) not in facts
    assert {f[0] for f in facts} >= {"draw", "fill", "atleast", "quantity", "level", "out"}


def test_a_generator_procedure_and_a_duck_typed_output_are_taken():
    class PddlstreamLike:  # PDDLStream's OptimizerOutput, by its attributes
        def __init__(self, assignments=(), facts=(), infeasible=()):
            self.assignments, self.facts, self.infeasible = list(assignments), list(facts), list(infeasible)

    inner = tank_procedure()

    def gen(outputs, facts, hint=None):
        out = inner(outputs, facts, hint)
        yield PddlstreamLike(out.assignments)

    s = solve(problem(gen), algorithm="adaptive", max_time=60)
    assert s.solved, s.reason
    check_tank_plan(s.plan)


def test_an_always_infeasible_optimizer_ends_the_run_without_a_plan(tmp_path):
    s = solve(problem(lambda outputs, facts, hint=None: OptimizerOutput()), algorithm="adaptive", max_time=60,
              event_log=tmp_path / "e.jsonl")
    assert not s.solved and s.reason == "gave_up"
    assert any(e["event"] == "optimizer_infeasible" for e in events_of(tmp_path / "e.jsonl"))


def test_an_infeasible_subset_blocks_only_those_facts(tmp_path):
    """The procedure names the facts that fail together (fill and atleast: a pour of this jug's variables cannot
    reach the target): only those are blocked, not the cluster's draw fact."""
    inner = tank_procedure()

    def fn(outputs, facts, hint=None):
        out = inner(outputs, facts, hint)
        if not out:
            return OptimizerOutput(infeasible=[{i for i, f in enumerate(facts) if f[0] in ("fill", "atleast")}])
        return out

    s = solve(problem(fn), algorithm="adaptive", max_time=60, event_log=tmp_path / "e.jsonl")
    assert s.solved, s.reason
    check_tank_plan(s.plan)
    blocked = [e["blocked"] for e in events_of(tmp_path / "e.jsonl") if e["event"] == "optimizer_infeasible"]
    assert len(blocked) >= 2 and all({f[0] for f in b} <= {"fill", "atleast"} for b in blocked)
    assert any({f[0] for f in b} == {"fill", "atleast"} for b in blocked)


def test_incremental_refuses_optimizers_by_name():
    with pytest.raises(ConfigError, match=r"incremental does not run optimizers \(:optimizer lp\)"):
        solve(problem(tank_procedure()), algorithm="incremental", max_time=10)


def test_a_missing_procedure_is_a_config_error():
    with pytest.raises(ConfigError, match="no procedure for optimizer 'lp'"):
        solve((DOMAIN, {}, STREAMS, {"amount": lambda a: a}, INIT, ("done",)), algorithm="adaptive", max_time=10)


def test_a_component_called_alone_hands_the_procedure_its_own_facts():
    """PDDLStream's ComponentStream: an eager or p_success=0 component is the procedure on its own facts."""
    from llmtamp.streams.procedures import component_fn
    from llmtamp.streams.adapters import LastBatch
    from llmtamp.streams.parser import parse_streams

    ge = parse_streams(STREAMS).get("lp-atleast")
    seen = []

    def fn(outputs, facts, hint=None):
        seen.append((outputs, facts, hint))
        return OptimizerOutput([()] if facts[0][1] >= facts[0][2] else [])

    passed, failed = next(component_fn(fn, ge).make(12, 10)), next(component_fn(fn, ge).make(2, 10))
    assert isinstance(passed, LastBatch) and passed == [()] and failed == []
    assert seen[0] == ([], [("atleast", 12, 10)], {})
