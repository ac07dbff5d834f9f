"""A fluent stream with outputs: a courier's route depends on where the crates stand when it drives.

A courier drives between spots of a corridor and carries one crate at a time. `plan-route` has
`:fluents (CrateAt)` and an output: it is called with the `CrateAt` facts of the state in which the plan drives,
and the route it returns records the crates it steers around. The goal (the crate moved to s0, the courier back
at s1) drives s0 -> s1 twice, in two states, so one optimistic route stands for two routes: each drive needs the
one planned in its own state, which `check_plan` verifies. With `junction`, a third spot s2 holds crate d, and
a crate standing at s2 blocks every route that neither starts nor ends there: the planner's first plan fails in
its state, and it must learn (from the failure in that state) to clear the junction first.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import from_gen_fn

DOMAIN = """
(define (domain courier-fluent)
  (:requirements :strips)
  (:predicates (Spot ?s) (Crate ?c) (At ?s) (CrateAt ?c ?s) (Carrying ?c) (Free) (Route ?a ?b ?r))
  (:action drive
    :parameters (?a ?b ?r)
    :precondition (and (At ?a) (Route ?a ?b ?r))
    :effect (and (At ?b) (not (At ?a))))
  (:action load
    :parameters (?c ?s)
    :precondition (and (At ?s) (CrateAt ?c ?s) (Free))
    :effect (and (Carrying ?c) (not (CrateAt ?c ?s)) (not (Free))))
  (:action unload
    :parameters (?c ?s)
    :precondition (and (At ?s) (Carrying ?c) (Spot ?s))
    :effect (and (CrateAt ?c ?s) (Free) (not (Carrying ?c)))))
"""

STREAMS = """
(define (stream courier-fluent)
  (:stream plan-route
    :inputs (?a ?b) :domain (and (Spot ?a) (Spot ?b))
    :fluents (CrateAt)
    :outputs (?r) :certified (Route ?a ?b ?r)))
"""


def route(a: str, b: str, crates: Iterable[tuple[str, str]], junction: bool = False) -> tuple | None:
    """The route from `a` to `b` around crates standing at those spots; None where a crate blocks the junction."""
    crates = tuple(sorted(crates))
    if junction and "s2" not in (a, b) and any(s == "s2" for _, s in crates):
        return None
    return ("route", a, b, crates)


def make_problem(calls: list[tuple] | None = None, junction: bool = False) -> PDDLStreamProblem:
    """Spots s0 and s1, the courier at s0, crate c at s1; the goal: c at s0 and the courier at s1 (with
    `junction`, also s2 holding crate d). Each call of the route planner appends (a, b, crates) to `calls`."""
    calls = [] if calls is None else calls

    def plan_route(a: str, b: str, fluents: Iterable[tuple] = ()) -> Iterator[tuple]:
        crates = [(f[1], f[2]) for f in fluents if f[0] == "crateat"]
        calls.append((a, b, tuple(sorted(crates))))
        r = route(a, b, crates, junction)
        if r is not None:
            yield (r,)

    init = [("Spot", "s0"), ("Spot", "s1"), ("Crate", "c"), ("At", "s0"), ("CrateAt", "c", "s1"), ("Free",)]
    if junction:
        init += [("Spot", "s2"), ("Crate", "d"), ("CrateAt", "d", "s2")]
    goal = ("and", ("CrateAt", "c", "s0"), ("At", "s1"))
    return PDDLStreamProblem(DOMAIN, STREAMS, {"plan-route": from_gen_fn(plan_route)}, init, goal)


def check_plan(problem: PDDLStreamProblem, plan: list[tuple[str, tuple]], junction: bool = False) -> None:
    """Independent replay: every drive follows the route planned for the crates as they stand then."""
    at = next(f[1] for f in problem.init if f[0] == "At")
    crates = {f[1]: f[2] for f in problem.init if f[0] == "CrateAt"}
    carrying = None
    for name, args in plan:
        if name == "drive":
            a, b, r = args
            assert at == a, f"drive from {a}: the courier is at {at}"
            expected = route(a, b, crates.items(), junction)
            assert expected is not None, f"drive {a}->{b}: the junction is blocked"
            assert r == expected, f"drive {a}->{b}: route {r} was planned for other crates"
            at = b
        elif name == "load":
            c, s = args
            assert carrying is None and at == s and crates.get(c) == s, f"load {c} at {s}: not there"
            del crates[c]
            carrying = c
        elif name == "unload":
            c, s = args
            assert carrying == c and at == s, f"unload {c} at {s}: not carried there"
            crates[c] = s
            carrying = None
        else:
            raise AssertionError(f"unknown action {name}")
    assert crates.get("c") == "s0" and at == "s1", f"goal not reached: crates {crates}, courier at {at}"
