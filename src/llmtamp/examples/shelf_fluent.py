"""A fluent-stream example: reaching into a shelf depends on which blocks are still in front.

Blocks stand in a row on a shelf at 1D depths; the gripper comes from depth 0 and reaches a block only if no
other block stands in front of it. `test-reachable` is a fluent test (`:fluents (AtPose)`): it receives the
`AtPose` facts of the state in which the plan wants to pick, so the planner learns, from its failures, to
stow the blocks in front first. The goal asks to hold the deepest block.
"""

from __future__ import annotations

from collections.abc import Iterable

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import from_fn, from_test

DOMAIN = """
(define (domain shelf-fluent)
  (:requirements :strips)
  (:predicates (Block ?b) (Pose ?b ?p) (Grasp ?b ?p ?g) (AtPose ?b ?p) (HandEmpty) (Holding ?b ?g)
               (Reachable ?b) (Stowed ?b))
  (:action pick
    :parameters (?b ?p ?g)
    :precondition (and (Grasp ?b ?p ?g) (AtPose ?b ?p) (HandEmpty) (Reachable ?b))
    :effect (and (Holding ?b ?g) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action stow
    :parameters (?b ?g)
    :precondition (and (Block ?b) (Holding ?b ?g))
    :effect (and (Stowed ?b) (HandEmpty) (not (Holding ?b ?g)))))
"""

STREAMS = """
(define (stream shelf-fluent)
  (:stream plan-grasp
    :inputs (?b ?p) :domain (Pose ?b ?p)
    :outputs (?g) :certified (Grasp ?b ?p ?g))
  (:stream test-reachable
    :inputs (?b) :domain (Block ?b)
    :fluents (AtPose)
    :certified (Reachable ?b)))
"""


def make_problem(n: int = 3) -> PDDLStreamProblem:
    """`n` blocks b0 (front) .. b{n-1} (back), 1 apart; the goal is to hold the back one."""
    if n < 1:
        raise ValueError("the shelf needs at least one block")
    depths = {f"b{i}": 1.0 + i for i in range(n)}

    def plan_grasp(block: str, depth: float) -> tuple[tuple[str, str, float]]:
        return (("grasp", block, depth),)  # a grasp approaching from the front, to that depth

    def reachable(block: str, fluents: Iterable[tuple] = ()) -> bool:
        here = depths[block]
        return not any(f[0] == "atpose" and f[1] != block and f[2] < here for f in fluents)

    init: list[tuple] = [("HandEmpty",)]
    for b, d in depths.items():
        init += [("Block", b), ("Pose", b, d), ("AtPose", b, d)]
    stream_map = {"plan-grasp": from_fn(plan_grasp), "test-reachable": from_test(reachable)}
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, ("exists", ["?g"], ("Holding", f"b{n - 1}", "?g")))


def check_plan(problem: PDDLStreamProblem, plan: list[tuple[str, tuple]]) -> None:
    """Independent replay with the shelf's own physics: every pick reaches past no block; the goal holds."""
    poses = {f[1]: f[2] for f in problem.init if f[0] == "AtPose"}
    held = None
    for name, args in plan:
        if name == "pick":
            b, p, g = args
            assert held is None and poses.get(b) == p, f"pick {b}: not at {p} or hand full"
            assert g == ("grasp", b, p), f"pick {b}: grasp {g} is not for this pose"
            blocking = [o for o, d in poses.items() if o != b and d < p]
            assert not blocking, f"pick {b}: {blocking} stand in front"
            held = b
            del poses[b]
        elif name == "stow":
            assert held == args[0], f"stow {args[0]}: not held"
            held = None
        else:
            raise AssertionError(f"unknown action {name}")
    goal_block = problem.goal[2][1]
    assert held == goal_block, f"holding {held}, not {goal_block}"
