"""An exogenous-stream example: a grasp can only be computed for a block once it has been scanned.

`plan-grasp` has the fluent condition `(Scanned ?b)` in its domain, a fact only the `scan` action adds, so
the grasps it certifies hold only in states after the scan (PDDLStream's exogenous streams). Blocks start
unscanned; the goal asks to hold some of them in turn (stowing in between).
"""

from __future__ import annotations

from collections.abc import Iterator

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import from_gen_fn

DOMAIN = """
(define (domain scan-exogenous)
  (:requirements :strips)
  (:predicates (Block ?b) (Pose ?b ?p) (Grasp ?b ?p ?g) (AtPose ?b ?p) (HandEmpty) (Holding ?b ?g)
               (Scanned ?b) (Stowed ?b))
  (:action scan
    :parameters (?b)
    :precondition (and (Block ?b) (HandEmpty))
    :effect (Scanned ?b))
  (:action pick
    :parameters (?b ?p ?g)
    :precondition (and (Grasp ?b ?p ?g) (AtPose ?b ?p) (HandEmpty))
    :effect (and (Holding ?b ?g) (not (AtPose ?b ?p)) (not (HandEmpty))))
  (:action stow
    :parameters (?b ?g)
    :precondition (and (Block ?b) (Holding ?b ?g))
    :effect (and (Stowed ?b) (HandEmpty) (not (Holding ?b ?g)))))
"""

STREAMS = """
(define (stream scan-exogenous)
  (:stream plan-grasp
    :inputs (?b ?p) :domain (and (Pose ?b ?p) (Scanned ?b))
    :outputs (?g) :certified (Grasp ?b ?p ?g)))
"""


def make_problem(n: int = 2) -> PDDLStreamProblem:
    """`n` unscanned blocks; goal: all stowed."""
    poses = {f"b{i}": (float(i), 0.0) for i in range(n)}

    def plan_grasp(block: str, pose: tuple[float, float]) -> Iterator[tuple[tuple[str, str, tuple[float, float]]]]:
        for side in ("top", "front"):
            yield ((side, block, pose),)

    init: list[tuple] = [("HandEmpty",)]
    for b, p in poses.items():
        init += [("Block", b), ("Pose", b, p), ("AtPose", b, p)]
    goal = ("and",) + tuple(("Stowed", b) for b in poses)
    return PDDLStreamProblem(DOMAIN, STREAMS, {"plan-grasp": from_gen_fn(plan_grasp)}, init, goal)


def check_plan(problem: PDDLStreamProblem, plan: list) -> None:
    """Independent replay: a block is picked only after its scan, with a grasp for its pose; all get stowed. A
    grasp computation in the plan (a StreamAction, engine.exogenous_steps) comes after the block's scan."""
    poses = {f[1]: f[2] for f in problem.init if f[0] == "AtPose"}
    scanned, stowed, held = set(), set(), None
    for step in plan:
        if len(step) == 3:  # StreamAction(name, inputs, outputs)
            assert step[0] == "plan-grasp" and step[1][0] in scanned, f"{step} before the scan"
            continue
        name, args = step
        if name == "scan":
            assert held is None, "scan with a full hand"
            scanned.add(args[0])
        elif name == "pick":
            b, p, g = args
            assert b in scanned, f"pick {b} before it was scanned"
            assert held is None and poses.get(b) == p and g[1:] == (b, p), f"bad pick {args}"
            held = b
            del poses[b]
        elif name == "stow":
            assert held == args[0], f"stow {args[0]}: not held"
            stowed.add(held)
            held = None
        else:
            raise AssertionError(f"unknown action {name}")
    wanted = {g[1] for g in problem.goal[1:]}
    assert wanted <= stowed, f"not stowed: {sorted(wanted - stowed)}"
