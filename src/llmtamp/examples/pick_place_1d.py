"""The classic PDDLStream toy: 1D pick-and-place where the goal region is occupied and must be cleared first.

Blocks of width 1 sit on a line; a gripper at a 1D configuration picks a block at its pose. The goal asks
block b0 to be inside the goal region [goal_lo, goal_lo + 1.5], which initially holds b1, so b1 must be moved
away first. `n` blocks in all (n >= 2).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import StreamInfo, from_fn, from_gen_fn, from_test

DOMAIN = """
(define (domain pick-place-1d)
  (:requirements :strips :derived-predicates :negative-preconditions :equality :action-costs)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?p) (Conf ?q) (Kin ?b ?q ?p) (Contained ?b ?p ?r)
               (CFree ?b1 ?p1 ?b2 ?p2) (AtPose ?b ?p) (AtConf ?q) (HandEmpty) (Holding ?b)
               (In ?b ?r) (Unsafe ?b ?p))
  (:functions (total-cost) (Distance ?q1 ?q2))
  (:derived (In ?b ?r) (exists (?p) (and (Contained ?b ?p ?r) (AtPose ?b ?p))))
  (:derived (Unsafe ?b ?p)
    (exists (?b2 ?p2) (and (Pose ?b ?p) (Pose ?b2 ?p2) (AtPose ?b2 ?p2) (not (= ?b ?b2))
                           (not (CFree ?b ?p ?b2 ?p2)))))
  (:action move
    :parameters (?q1 ?q2)
    :precondition (and (Conf ?q1) (Conf ?q2) (AtConf ?q1))
    :effect (and (AtConf ?q2) (not (AtConf ?q1)) (increase (total-cost) (Distance ?q1 ?q2))))
  (:action pick
    :parameters (?b ?p ?q)
    :precondition (and (Kin ?b ?q ?p) (AtPose ?b ?p) (HandEmpty) (AtConf ?q))
    :effect (and (Holding ?b) (not (AtPose ?b ?p)) (not (HandEmpty)) (increase (total-cost) 1)))
  (:action place
    :parameters (?b ?p ?q)
    :precondition (and (Kin ?b ?q ?p) (Holding ?b) (AtConf ?q) (not (Unsafe ?b ?p)))
    :effect (and (AtPose ?b ?p) (HandEmpty) (not (Holding ?b)) (increase (total-cost) 1))))
"""

STREAMS = """
(define (stream pick-place-1d)
  (:stream sample-region
    :inputs (?b ?r) :domain (and (Block ?b) (Region ?r))
    :outputs (?p) :certified (and (Pose ?b ?p) (Contained ?b ?p ?r)))
  (:stream inverse-kinematics
    :inputs (?b ?p) :domain (Pose ?b ?p)
    :outputs (?q) :certified (and (Conf ?q) (Kin ?b ?q ?p)))
  (:stream test-cfree
    :inputs (?b1 ?p1 ?b2 ?p2) :domain (and (Pose ?b1 ?p1) (Pose ?b2 ?p2))
    :certified (CFree ?b1 ?p1 ?b2 ?p2))
  (:function (Distance ?q1 ?q2) (and (Conf ?q1) (Conf ?q2))))
"""

WIDTH = 1.0


def make_problem(n: int = 2, seed: int = 0, goal_lo: float = 6.0) -> PDDLStreamProblem:
    if n < 2:
        raise ValueError("the toy needs at least 2 blocks (b0 and the blocker b1)")
    rng = np.random.default_rng(seed)
    regions = {"table": (-4.0 * n - 4.0, 4.0), "goal": (goal_lo, goal_lo + 1.5 * WIDTH)}
    blocks = [f"b{i}" for i in range(n)]
    poses = {"b0": 0.0, "b1": goal_lo + 0.75 * WIDTH}
    for i in range(2, n):
        poses[f"b{i}"] = -2.0 * i
    q0 = 0.0

    def sample_region(block: str, region: str) -> Iterator[tuple[float]]:
        lo, hi = regions[region]
        while True:
            yield (float(rng.uniform(lo + WIDTH / 2, hi - WIDTH / 2)),)

    def inverse_kinematics(block: str, pose: float) -> tuple[float]:
        return (float(pose),)

    def cfree(b1: str, p1: float, b2: str, p2: float) -> bool:
        return abs(p1 - p2) >= WIDTH

    def distance(q1: float, q2: float) -> float:
        return 1.0 + abs(q2 - q1)

    init = [("AtConf", q0), ("Conf", q0), ("HandEmpty",)]
    for r in regions:
        init.append(("Region", r))
    for b in blocks:
        init += [("Block", b), ("Pose", b, poses[b]), ("AtPose", b, poses[b])]
        if regions["table"][0] <= poses[b] <= regions["table"][1]:
            init.append(("Contained", b, poses[b], "table"))
        if regions["goal"][0] <= poses[b] - WIDTH / 2 and poses[b] + WIDTH / 2 <= regions["goal"][1]:
            init.append(("Contained", b, poses[b], "goal"))
    stream_map = {
        "sample-region": from_gen_fn(sample_region),
        "inverse-kinematics": from_fn(inverse_kinematics),
        "test-cfree": from_test(cfree),
        "distance": distance,
    }
    goal = ("In", "b0", "goal")
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, goal)


STREAM_INFO = {"test-cfree": StreamInfo(p_success=1e-3)}
