"""A 2D pick-and-place with regions, in the style of PDDLStream's continuous_tamp (written for llmtamp).

Square blocks (side `WIDTH`) rest on a plane at poses (x, y); rectangular regions are where they may go. A
free-flying gripper at a 2D configuration picks a block from above with a grasp offset, moving along
straight-line motions whose cost is their length. Streams sample poses in regions, compute the grasp, the
configuration (inverse kinematics) and the motion, and test region containment and pairwise collisions.

Variants (`make_problem(variant)`):
  basic    one block to carry into the goal region, nothing in the way
  blocked  the goal region holds another block that must be moved away first
  tight    like blocked, and the goal region is only a little wider than a block
  pack     three blocks into one goal region that fits them only side by side
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import StreamInfo, from_fn, from_gen_fn, from_test

DOMAIN = """
(define (domain planar-tamp)
  (:requirements :strips :derived-predicates :negative-preconditions :equality :action-costs)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (Grasp ?b ?g) (Conf ?q) (Kin ?b ?q ?p ?g)
               (Motion ?q1 ?t ?q2) (Contain ?b ?p ?r) (CFree ?b1 ?p1 ?b2 ?p2)
               (AtPose ?b ?p) (AtConf ?q) (AtGrasp ?b ?g) (HandEmpty) (CanMove)
               (In ?b ?r) (Unsafe ?b ?p))
  (:functions (Dist ?q1 ?q2))
  (:derived (In ?b ?r) (exists (?p) (and (Contain ?b ?p ?r) (AtPose ?b ?p))))
  (:derived (Unsafe ?b ?p)
    (exists (?b2 ?p2) (and (Pose ?b ?p) (Pose ?b2 ?p2) (AtPose ?b2 ?p2) (not (= ?b ?b2))
                           (not (CFree ?b ?p ?b2 ?p2)))))
  (:action move
    :parameters (?q1 ?t ?q2)
    :precondition (and (Motion ?q1 ?t ?q2) (AtConf ?q1) (CanMove))
    :effect (and (AtConf ?q2) (not (AtConf ?q1)) (not (CanMove)) (increase (total-cost) (Dist ?q1 ?q2))))
  (:action pick
    :parameters (?b ?p ?g ?q)
    :precondition (and (Kin ?b ?q ?p ?g) (AtPose ?b ?p) (HandEmpty) (AtConf ?q))
    :effect (and (AtGrasp ?b ?g) (CanMove) (not (AtPose ?b ?p)) (not (HandEmpty)) (increase (total-cost) 1)))
  (:action place
    :parameters (?b ?p ?g ?q)
    :precondition (and (Kin ?b ?q ?p ?g) (AtGrasp ?b ?g) (AtConf ?q) (not (Unsafe ?b ?p)))
    :effect (and (AtPose ?b ?p) (HandEmpty) (CanMove) (not (AtGrasp ?b ?g)) (increase (total-cost) 1))))
"""

STREAMS = """
(define (stream planar-tamp)
  (:stream sample-pose
    :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contain ?b ?p ?r)))
  (:stream test-contain
    :inputs (?b ?p ?r) :domain (and (Pose ?b ?p) (Region ?r))
    :certified (Contain ?b ?p ?r))
  (:stream sample-grasp
    :inputs (?b) :domain (Block ?b)
    :outputs (?g) :certified (Grasp ?b ?g))
  (:stream inverse-kinematics
    :inputs (?b ?p ?g) :domain (and (Pose ?b ?p) (Grasp ?b ?g))
    :outputs (?q) :certified (and (Conf ?q) (Kin ?b ?q ?p ?g)))
  (:stream plan-motion
    :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2))
    :outputs (?t) :certified (Motion ?q1 ?t ?q2))
  (:stream test-cfree
    :inputs (?b1 ?p1 ?b2 ?p2) :domain (and (Pose ?b1 ?p1) (Pose ?b2 ?p2))
    :certified (CFree ?b1 ?p1 ?b2 ?p2))
  (:function (Dist ?q1 ?q2) (and (Conf ?q1) (Conf ?q2))))
"""

WIDTH = 1.0
GRASP_HEIGHT = 0.5  # the gripper sits this far above the block's centre
VARIANTS = ("basic", "blocked", "tight", "pack")
STREAM_INFO = {"test-cfree": StreamInfo(p_success=1e-3), "test-contain": StreamInfo(p_success=0.1)}

Point = tuple[float, float]  # a pose, grasp offset or configuration
Rect = tuple[float, float, float, float]  # a region (x_lo, y_lo, x_hi, y_hi)


def _scene(variant: str) -> tuple[dict[str, Rect], dict[str, Point], list[str]]:
    """Regions (x_lo, y_lo, x_hi, y_hi), initial poses, goal blocks."""
    table = (-8.0, -2.0, 3.0, 2.0)
    if variant == "basic":
        return {"table": table, "red": (5.0, -1.0, 8.0, 1.0)}, {"a": (0.0, 0.0)}, ["a"]
    if variant == "blocked":
        return {"table": table, "red": (5.0, -1.0, 7.0, 1.0)}, {"a": (0.0, 0.0), "b": (6.0, 0.0)}, ["a"]
    if variant == "tight":
        return {"table": table, "red": (5.0, -0.6, 6.2, 0.6)}, {"a": (0.0, 0.0), "b": (5.6, 0.0)}, ["a"]
    if variant == "pack":
        poses = {"a": (-2.0, 0.0), "b": (-4.0, 0.0), "c": (-6.0, 0.0)}
        return {"table": table, "red": (5.0, -1.0, 9.0, 1.0)}, poses, ["a", "b", "c"]
    raise ValueError(f"unknown variant {variant!r}; choose from {', '.join(VARIANTS)}")


def contained(pose: Point, region: Rect) -> bool:
    x, y = pose
    x0, y0, x1, y1 = region
    h = WIDTH / 2
    return x0 <= x - h and x + h <= x1 and y0 <= y - h and y + h <= y1


def collides(p1: Point, p2: Point) -> bool:
    return abs(p1[0] - p2[0]) < WIDTH and abs(p1[1] - p2[1]) < WIDTH


@dataclass
class PlanarProblem(PDDLStreamProblem):
    """The PDDLStream problem plus the scene's regions, which check_plan needs (the engine ignores them)."""

    regions: dict[str, Rect] = field(default_factory=dict)


def make_problem(variant: str = "blocked", seed: int = 0) -> PlanarProblem:
    regions, poses, goal_blocks = _scene(variant)
    rng = np.random.default_rng(seed)
    q0 = (0.0, 3.0)

    def sample_pose(block: str, region: str) -> Iterator[tuple[Point]]:
        x0, y0, x1, y1 = regions[region]
        h = WIDTH / 2
        while True:
            yield ((round(float(rng.uniform(x0 + h, x1 - h)), 3), round(float(rng.uniform(y0 + h, y1 - h)), 3)),)

    def grasp(block: str) -> tuple[Point]:
        return ((0.0, GRASP_HEIGHT),)

    def inverse_kinematics(block: str, pose: Point, g: Point) -> tuple[Point]:
        return ((pose[0] + g[0], pose[1] + g[1]),)

    def plan_motion(q1: Point, q2: Point) -> tuple[tuple[Point, Point]]:
        return ((q1, q2),)  # a straight line, as its two endpoints

    def dist(q1: Point, q2: Point) -> float:
        return round(math.dist(q1, q2), 3) + 0.1

    init = [("AtConf", q0), ("Conf", q0), ("HandEmpty",), ("CanMove",)]
    init += [("Region", r) for r in regions]
    for b, p in poses.items():
        init += [("Block", b), ("Pose", b, p), ("AtPose", b, p)]
    stream_map = {
        "sample-pose": from_gen_fn(sample_pose),
        "test-contain": from_test(lambda b, p, r: contained(p, regions[r])),
        "sample-grasp": from_fn(grasp),
        "inverse-kinematics": from_fn(inverse_kinematics),
        "plan-motion": from_fn(plan_motion),
        "test-cfree": from_test(lambda b1, p1, b2, p2: not collides(p1, p2)),
        "dist": dist,
    }
    goal = ("and",) + tuple(("In", b, "red") for b in goal_blocks)
    return PlanarProblem(DOMAIN, STREAMS, stream_map, init, goal, regions=regions)


def check_plan(problem: PlanarProblem, plan: list[tuple[str, tuple]]) -> float:
    """Independent replay with the scene's own geometry; returns the plan's cost."""
    poses = {f[1]: f[2] for f in problem.init if f[0] == "AtPose"}
    conf = next(f[1] for f in problem.init if f[0] == "AtConf")
    held, can_move, cost = None, True, 0.0
    for name, args in plan:
        if name == "move":
            q1, t, q2 = args
            assert can_move and q1 == conf and t == (q1, q2), f"bad move {args} from {conf}"
            conf, can_move = q2, False
            cost += round(math.dist(q1, q2), 3) + 0.1
            continue
        b, p, g, q = args
        assert q == conf == (p[0] + g[0], p[1] + g[1]), f"{name} {b}: gripper at {conf}, not above {p}"
        if name == "pick":
            assert held is None and poses.get(b) == p, f"pick {b}: not at {p} or hand full"
            held = (b, g)
            del poses[b]
        elif name == "place":
            assert held == (b, g), f"place {b}: not held with {g}"
            for other, p2 in poses.items():
                assert not collides(p, p2), f"place {b} at {p} collides with {other} at {p2}"
            poses[b] = p
            held = None
        else:
            raise AssertionError(f"unknown action {name}")
        can_move = True
        cost += 1
    for part in problem.goal[1:]:
        _, b, r = part
        assert b in poses and contained(poses[b], problem.regions[r]), f"{b} is not in {r}: {poses.get(b)}"
    return cost
