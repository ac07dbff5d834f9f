"""A greedy sequential planner over the domain's own streams: move the named blocks in the given order.

It is no TAMP solver (it never backtracks over the order); it exists to build plans whose structure is known in
advance, e.g. to measure what a particular strategy costs (Blocked's far detour) or to exercise the simulator.
"""

from __future__ import annotations

from typing import Any

from llmtamp.domains.pick_place.instance import ARM
from llmtamp.domains.pick_place.model import ArmTraj, BaseConf, BaseTraj, Grasp, Pose
from llmtamp.domains.pick_place.streams import PickPlaceStreams, distance

Plan = list[tuple[str, tuple]]


def _clear(streams: PickPlaceStreams, poses: dict[str, Pose | None], body: str, pose: Pose, grasp: Grasp,
           traj: ArmTraj, placing: bool) -> bool:
    for other, p2 in poses.items():
        if other == body or p2 is None:
            continue
        if placing and not streams.cfree_pose_pose(body, pose, other, p2):
            return False
        if not (streams.cfree_approach_pose(body, pose, grasp, other, p2) and streams.cfree_traj_pose(traj, other, p2)):
            return False
    return True


def _reach(streams: PickPlaceStreams, poses: dict[str, Pose | None], body: str, pose: Pose, grasps: list[Grasp],
           base: BaseConf, placing: bool, tries: int) -> tuple[Grasp, BaseConf, ArmTraj, BaseTraj] | None:
    """A (grasp, conf, arm traj, base traj) that manipulates `body` at `pose` from a base reached from `base`."""
    for grasp in grasps:
        gen = streams.inverse_kinematics(ARM, body, pose, grasp)
        for _ in range(tries):
            out: Any = next(gen, False)  # (conf, traj), None (no solution this call) or False (exhausted)
            if out is False:
                break  # the approach hits a fixed body: this grasp is dead here
            if out is None or not _clear(streams, poses, body, pose, grasp, out[1], placing):
                continue
            motion = streams.plan_base_motion(base, out[0])
            if motion is not None:
                return grasp, out[0], out[1], motion[0]
    return None


def plan_moves(
    streams: PickPlaceStreams, moves: list[tuple[str, str]], tries: int = 60, restarts: int = 5
) -> tuple[Plan, float] | None:
    """Plan (block, surface) moves in order, restarting from scratch when a step finds nothing (an earlier
    placement may have blocked a later step); returns the plan and its cost, or None."""
    for _ in range(restarts):
        found = _plan_once(streams, moves, tries)
        if found is not None:
            return found
    return None


def _plan_once(streams: PickPlaceStreams, moves: list[tuple[str, str]], tries: int) -> tuple[Plan, float] | None:
    scene = streams.scene
    poses: dict[str, Pose | None] = dict(scene.initial)
    base = scene.base_start
    plan: Plan = []
    cost = 0.0
    for body, surface in moves:
        grasps = [g for (g,) in streams.grasp_list(body)]
        start = poses[body]
        assert start is not None, f"{body} is moved twice without being placed"
        found = _reach(streams, poses, body, start, grasps, base, False, tries)
        if found is None:
            return None
        grasp, q, traj, motion = found
        plan += [("move_base", (base, q, motion)), ("pick", (ARM, body, poses[body], grasp, q, traj))]
        cost += distance(base, q) + 1
        base = q
        poses[body] = None
        sampler = streams.sample_pose(body, surface)
        for _ in range(tries):
            (target,) = next(sampler) or (None,)
            if target is None:
                continue
            placed = _reach(streams, poses, body, target, [grasp], base, True, max(1, tries // 4))
            if placed is not None:
                break
        else:
            return None
        _, q, traj, motion = placed
        plan += [("move_base", (base, q, motion)), ("place", (ARM, body, target, grasp, q, traj))]
        cost += distance(base, q) + 1
        base = q
        poses[body] = target
    return plan, cost
