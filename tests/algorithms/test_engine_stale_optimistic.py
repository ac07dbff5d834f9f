"""Optimistic facts of a called (disabled) instance stop joining into new instances (engine.retract_stale).

An ATM problem of ours: an amount sampler (an infinite generator, one amount per call) feeds a withdrawal
whose domain is a Cartesian product (an amount, a pocket balance, a machine balance: no shared variable).
Every optimistic balance pairs with every other balance, so when the sampler's first real amount arrived it
joined with the optimistic balances derived from the sampler's own (now disabled) optimistic amount: PDDLStream's
cashpoint example made ~10^5 such instances and timed out. PDDLStream rebuilds its optimistic layer from the live
instances every iteration, so those facts vanish there.
"""

from __future__ import annotations

import itertools

import pytest

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.algorithms.levels import active_set
from llmtamp.algorithms.run_state import RunState
from llmtamp.planners import FastDownwardPlanner
from llmtamp.settings.engine import EngineSettings
from llmtamp.streams import from_fn, from_gen_fn, from_test
from llmtamp.streams.info import StreamInfo

DOMAIN = """
(define (domain atm)
  (:requirements :strips)
  (:predicates (Amount ?a) (Pocket ?c) (Till ?c) (Target ?c) (AtLeast ?c ?t) (Takes ?a ?p1 ?p2 ?m1 ?m2)
               (Holds ?c) (Machine ?m) (Stocked ?m ?c) (Done))
  (:action take
    :parameters (?m ?a ?p1 ?p2 ?m1 ?m2)
    :precondition (and (Machine ?m) (Takes ?a ?p1 ?p2 ?m1 ?m2) (Holds ?p1) (Stocked ?m ?m1))
    :effect (and (Holds ?p2) (Stocked ?m ?m2) (not (Holds ?p1)) (not (Stocked ?m ?m1))))
  (:action leave
    :parameters (?p ?t)
    :precondition (and (Holds ?p) (AtLeast ?p ?t))
    :effect (Done)))
"""

STREAMS = """
(define (stream atm)
  (:stream sample-amount
    :outputs (?a) :certified (Amount ?a))
  (:stream at-least
    :inputs (?p ?t) :domain (and (Pocket ?p) (Target ?t)) :certified (AtLeast ?p ?t))
  (:stream take
    :inputs (?a ?p1 ?m1) :domain (and (Amount ?a) (Pocket ?p1) (Till ?m1))
    :outputs (?p2 ?m2) :certified (and (Pocket ?p2) (Till ?m2) (Takes ?a ?p1 ?p2 ?m1 ?m2))))
"""

AMOUNTS = (26, 10, 27, 5)  # cycled: the first amount, taken from each machine, reaches 50 from 2


def make_problem() -> PDDLStreamProblem:
    """Two machines of 30; the pocket holds 2 and must reach 50."""
    def amounts():
        for a in itertools.cycle(AMOUNTS):
            yield (a,)

    stream_map = {"sample-amount": from_gen_fn(amounts),
                  "at-least": from_test(lambda p, t: p >= t),
                  "take": from_fn(lambda a, p, m: (p + a, m - a) if m >= a else None)}
    init = [("Pocket", 2), ("Holds", 2), ("Pocket", 50), ("Target", 50), ("Till", 30),
            ("Machine", "m1"), ("Machine", "m2"), ("Stocked", "m1", 30), ("Stocked", "m2", 30)]
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, ("Done",))


INFO = {"at-least": StreamInfo(eager=True)}


def _resting_on(state: RunState, seeds: set[str]) -> set[str]:
    """The optimistic objects derived, through optimistic results, from the objects in `seeds`."""
    out = set(seeds)
    grew = True
    while grew:
        grew = False
        for obj, r in state.facts.opt_origin.items():
            if obj not in out and out.intersection(r.instance.inputs):
                out.add(obj)
                grew = True
    return out


def _state(**kwargs) -> RunState:
    return RunState(make_problem(), planner=FastDownwardPlanner(), stream_info=INFO, engine=EngineSettings(**kwargs))


@pytest.mark.parametrize("retract", [True, False])
def test_a_called_samplers_optimistic_facts_stop_joining(retract):
    state = _state(retract_stale=retract)
    try:
        for limit in range(3):
            state.facts.expand(limit)
        sampler = state.facts.instance(state.task.streams["sample-amount"], ())
        stale = _resting_on(state, set(sampler.optimistic_results[0].outputs))
        assert len(stale) >= 5  # the amount, and the balances after one and two withdrawals of it
        before = set(state.facts.instantiator.instances)
        state.facts.call(sampler, disable=True)  # the first real amount, 26
        state.facts.expand(3)
        new = [i for k, i in state.facts.instantiator.instances.items() if k not in before]
        assert any(i.inputs[0] == state.table.name(26) for i in new)  # the real amount joined
        on_stale = [i for i in new if stale.intersection(i.inputs)]
        if retract:
            assert not on_stale, f"instances over the called sampler's optimistic facts: {on_stale[:3]}"
        else:  # the old behaviour the switch keeps: the real amount pairs with the stale balances
            assert on_stale
        # the optimistic task is the same either way: stale facts were never in it
        assert not stale.intersection(a for f in active_set(state.facts, 3).complexity for a in f[1:])
    finally:
        state.planner.close()


def test_facts_join_again_when_their_instance_is_enabled_again():
    """FOCUSED re-enables the instances it disabled when the limit rises: their facts must come back."""
    state = _state()
    try:
        for limit in range(3):
            state.facts.expand(limit)
        sampler = state.facts.instance(state.task.streams["sample-amount"], ())
        amount = sampler.optimistic_results[0].outputs[0]
        state.facts.call(sampler, disable=True)
        state.facts.expand(3)
        assert ("amount", amount) not in state.facts.instantiator.facts
        assert amount not in {a for f in active_set(state.facts, 3).complexity for a in f[1:]}
        sampler.disabled = False
        state.facts.expand(3)
        assert ("amount", amount) in state.facts.instantiator.facts
        assert amount in {a for f in active_set(state.facts, 3).complexity for a in f[1:]}
    finally:
        state.planner.close()


@pytest.mark.parametrize("algorithm", ["adaptive", "focused"])
def test_atm_problem_solves_without_joining_stale_facts(algorithm):
    from llmtamp.algorithms.adaptive import solve_adaptive
    from llmtamp.algorithms.focused import solve_focused

    state = _state()
    try:
        cand = (solve_adaptive if algorithm == "adaptive" else solve_focused)(state)
        assert cand is not None and [a for a, _ in cand.plan] == ["take", "take", "leave"]
        # without retraction: ~34,000 instances (adaptive) / ~26,000 (focused), most over stale balances
        assert state.facts.instantiator.created < 15_000, state.facts.instantiator.created
    finally:
        state.planner.close()


# An unsolvable problem: a sampler's outputs feed only an action, never another stream, and no plan reaches the
# goal. Raising the limit past the sampler's optimistic output adds nothing, so each algorithm gives up there.
UNSOLVABLE_DOMAIN = """
(define (domain dead-end)
  (:requirements :strips)
  (:predicates (Seed ?s) (Spot ?p) (Reached) (Never))
  (:action go
    :parameters (?p)
    :precondition (and (Spot ?p) (Never))
    :effect (Reached)))
"""

UNSOLVABLE_STREAMS = """
(define (stream dead-end)
  (:stream sample-spot
    :inputs (?s) :domain (Seed ?s) :outputs (?p) :certified (Spot ?p)))
"""


@pytest.mark.parametrize("algorithm", ["adaptive", "bilevel", "focused"])
def test_an_exhausted_task_gives_up_without_an_extra_limit(algorithm):
    """A fact at the join limit whose with-outputs part no stream can use must not count as pending work
    (919ef72 deferred that part and every run then raised the limit once more: an LLM planner's refusal was
    asked again instead of ending the run)."""
    from llmtamp.algorithms.api import solve

    problem = PDDLStreamProblem(UNSOLVABLE_DOMAIN, UNSOLVABLE_STREAMS,
                                {"sample-spot": from_fn(lambda s: (s + 1,))}, [("Seed", 0)], ("Reached",))
    solution = solve(problem, algorithm=algorithm, max_time=30)
    assert solution.reason == "gave_up"
    # limit 0 (no spot yet), limit 1 (the optimistic spot): FD proves both unsolvable, nothing lies beyond
    assert solution.stats["planner_calls"] == 2, solution.stats


def test_would_complete_sees_deferred_parts_join_each_other_and_joins_nothing():
    from llmtamp.algorithms.instances import Instantiator
    from llmtamp.streams.parser import parse_stream_files

    streams = parse_stream_files("""
(define (stream pairs)
  (:stream combine :inputs (?a ?b) :domain (and (Left ?a) (Right ?b)) :outputs (?c) :certified (Made ?c))
  (:stream check :inputs (?a) :domain (Left ?a) :certified (Fine ?a)))
""").streams
    inst = Instantiator(list(streams))
    c = lambda fact: 0  # noqa: E731
    assert [i.stream.name for i in inst.add_fact(("left", "x"), c, with_outputs=False)] == ["check"]
    assert not inst.would_complete([("left", "x")])  # no Right fact anywhere
    inst.add_fact(("right", "y"), c, with_outputs=False)
    # each part alone has no partner among the fully joined facts; together they complete combine(x, y)
    assert not inst.would_complete([("left", "x")]) and inst.would_complete([("left", "x"), ("right", "y")])
    assert ("combine", ("x", "y")) not in inst.instances and inst.facts[("left", "x")] is False
    assert [i.inputs for i in inst.add_fact(("left", "x"), c)] == []  # ("right", "y") has not joined combine yet
    assert [i.inputs for i in inst.add_fact(("right", "y"), c)] == [("x", "y")]
    assert not inst.would_complete([("left", "x"), ("right", "y")])  # both joined fully: nothing left
