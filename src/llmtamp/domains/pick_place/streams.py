"""The Python side of stream.pddl: samplers, inverse kinematics, base motion, collision tests, Distance.

All randomness comes from one ``numpy.random.Generator`` handed in by the domain builder; the base planner has
its own child generator so its roadmap does not depend on the order of stream calls.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from llmtamp.domains.pick_place import robot
from llmtamp.domains.pick_place.checks import SceneChecks
from llmtamp.domains.pick_place.model import POSE_LIFT, ArmTraj, BaseConf, BaseTraj, Grasp, Pose, Scene
from llmtamp.errors import ConfigError
from llmtamp.geometry.motion import FootprintPlanner
from llmtamp.geometry.shapes import Box, collide, obb_overlap, rotated_half_extent, z_overlap
from llmtamp.identity import BASES
from llmtamp.streams import StreamInfo, from_fn, from_gen_fn, from_list_fn, from_test

log = logging.getLogger(__name__)

POSE_TRIES = 50  # placement tries per sample-pose call
IK_ATTEMPTS = {"adaptive": 1, "bilevel": 25, "focused": 1, "incremental": 1}
BASE_DRAWS = 8  # base draws per IK attempt (the first clear one is used)
DISTANCE_SCALE = 0.25

STREAM_INFO = {
    "test-cfree-pose-pose": StreamInfo(p_success=1e-3),
    "test-cfree-approach-pose": StreamInfo(p_success=1e-2),
    "test-cfree-traj-pose": StreamInfo(p_success=1e-1),
    "plan-base-motion": StreamInfo(overhead=10.0),
    "Distance": StreamInfo(opt_value=1.0),
}


def distance(q1: BaseConf, q2: BaseConf) -> float:
    """Base-move cost: 1 + planar distance / 0.25 (its optimistic value is 1)."""
    return 1.0 + math.hypot(q2.x - q1.x, q2.y - q1.y) / DISTANCE_SCALE


def placement_candidates(
    size: tuple[float, float, float], surface: Box, rng: np.random.Generator, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The placement law: yaw uniform in [-pi, pi), centre uniform over the (axis-aligned) surface rectangle
    shrunk by half the rotated block's extent. Returns x, y, yaw and whether the block fits at that yaw."""
    yaw = rng.uniform(-math.pi, math.pi, n)
    ex, ey = rotated_half_extent(size[0] / 2, size[1] / 2, yaw)
    lo_x, hi_x = surface.x - surface.hx + ex, surface.x + surface.hx - ex
    lo_y, hi_y = surface.y - surface.hy + ey, surface.y + surface.hy - ey
    x = rng.uniform(np.minimum(lo_x, hi_x), np.maximum(lo_x, hi_x))
    y = rng.uniform(np.minimum(lo_y, hi_y), np.maximum(lo_y, hi_y))
    return x, y, yaw, np.less_equal(lo_x, hi_x) & np.less_equal(lo_y, hi_y)


@dataclass
class PickPlaceStreams:
    """Stream functions bound to one scene, one generator and one algorithm's settings."""

    scene: Scene
    rng: np.random.Generator
    algorithm: str = "adaptive"
    planner: FootprintPlanner = field(init=False)
    checks: SceneChecks = field(init=False)

    def __post_init__(self) -> None:
        if self.algorithm not in BASES:
            raise ConfigError(f"unknown algorithm {self.algorithm!r}: expected one of {', '.join(BASES)}")
        (planner_seed,) = self.rng.spawn(1)
        self.planner = FootprintPlanner(robot.FOOTPRINT, self.scene.fixed, self.scene.limits, planner_seed)
        self.checks = SceneChecks(self.scene)

    # ------------------------------------------------------------------ streams
    def sample_pose(self, body: str, surface: str) -> Iterator[tuple[Pose] | None]:
        """Infinite: each call makes up to 50 placement tries (vectorized) and yields one pose or nothing."""
        block = self.scene.blocks[body]
        surf = self.scene.surfaces[surface]
        sx, sy, sz = block.size
        z = surf.top + sz / 2 + POSE_LIFT
        obstacles = self.checks.fixed_except(surface)
        obstacles = obstacles.subset(z_overlap(obstacles.zs[:, 0], obstacles.zs[:, 1], z - sz / 2, z + sz / 2))
        half = np.array([sx / 2, sy / 2])
        while True:
            x, y, yaw, ok = placement_candidates(block.size, surf.box, self.rng, POSE_TRIES)
            if len(obstacles):
                centers = np.column_stack([x, y])[:, None]
                ok &= ~np.any(
                    obb_overlap(centers, half, yaw[:, None], obstacles.centers, obstacles.halves, obstacles.yaws), axis=1
                )
            idx = np.flatnonzero(ok)
            yield (Pose(body, float(x[idx[0]]), float(y[idx[0]]), z, float(yaw[idx[0]]), surface),) if len(idx) else None

    def grasp_list(self, body: str) -> list[tuple[Grasp]]:
        grasps = robot.grasps_for(self.scene.blocks[body], self.scene.grasp_kind)
        order = self.rng.permutation(len(grasps))
        return [(grasps[i],) for i in order]

    def grasp_gen(self, body: str) -> Iterator[tuple[Grasp]]:
        yield from self.grasp_list(body)

    def inverse_kinematics(
        self, arm: str, body: str, pose: Pose, grasp: Grasp
    ) -> Iterator[tuple[BaseConf, ArmTraj] | None]:
        """Infinite per (o, p, g) unless the approach hits a fixed body (then it ends at once).

        Each attempt draws base confs from the reach annulus until one stands clear of the fixed bodies (at most
        BASE_DRAWS, one vectorized test; the stand-in for the reference's inverse-reachability database), then
        checks the arm sweep. A call makes IK_ATTEMPTS[algorithm] attempts and yields nothing if all fail.
        """
        block = self.scene.blocks[body]
        fixed = self.checks.fixed_except(pose.surface)
        if self.checks.approach_sweep(pose, grasp).any_pairwise(fixed):
            return
        tool = robot.tool_frame(pose, grasp)
        attempts = IK_ATTEMPTS[self.algorithm]
        while True:
            found = None
            cands = robot.sample_bases(pose, grasp, self.rng, attempts * BASE_DRAWS)
            free = self.planner.free(cands).reshape(attempts, BASE_DRAWS)
            for row in range(attempts):
                if not free[row].any():
                    continue
                x, y, yaw = cands[row * BASE_DRAWS + int(np.argmax(free[row]))].tolist()
                base = BaseConf(x, y, yaw)
                if robot.reachable(base, tool):
                    continue
                traj = robot.arm_trajectory(block, pose, grasp, base)
                if traj.robot.any_pairwise(self.scene.fixed) or traj.held.any_pairwise(fixed):
                    continue
                found = (base, traj)
                break
            yield found

    def plan_base_motion(self, q1: BaseConf, q2: BaseConf) -> tuple[BaseTraj] | None:
        path = self.planner.plan(q1.array, q2.array)
        if path is None:
            log.debug("no base path %r -> %r", q1, q2)
            return None
        return (BaseTraj(q1, q2, path),)

    def cfree_pose_pose(self, o1: str, p1: Pose, o2: str, p2: Pose) -> bool:
        if o1 == o2:
            return True
        return not collide(self.checks.box_of(p1), self.checks.box_of(p2))

    def cfree_approach_pose(self, o1: str, p1: Pose, g1: Grasp, o2: str, p2: Pose) -> bool:
        if o1 == o2:
            return True
        return not self.checks.approach_sweep(p1, g1).any_hit(self.checks.box_of(p2))

    def cfree_traj_pose(self, traj: ArmTraj, o2: str, p2: Pose) -> bool:
        if o2 == traj.body:
            return True
        box = self.checks.box_of(p2)
        return not (traj.robot.any_hit(box) or traj.held.any_hit(box))

    def stream_map(self) -> dict:
        grasps = from_gen_fn(self.grasp_gen) if self.algorithm == "bilevel" else from_list_fn(self.grasp_list)
        return {
            "sample-pose": from_gen_fn(self.sample_pose),
            "sample-grasp": grasps,
            "inverse-kinematics": from_gen_fn(self.inverse_kinematics),
            "plan-base-motion": from_fn(self.plan_base_motion),
            "test-cfree-pose-pose": from_test(self.cfree_pose_pose),
            "test-cfree-approach-pose": from_test(self.cfree_approach_pose),
            "test-cfree-traj-pose": from_test(self.cfree_traj_pose),
            "Distance": distance,
        }
