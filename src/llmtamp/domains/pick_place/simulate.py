"""Ground-truth replay of a pick-and-place plan: every constraint re-derived from the values themselves.

Nothing certified by the streams is trusted: the base path is re-interpolated and checked against the fixed
bodies, reach is re-tested, and the approach and arm sweeps are rebuilt from (pose, grasp, base conf) and
checked against the fixed bodies and against every other block at its *current* pose.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from llmtamp.domains.base import SimResult
from llmtamp.domains.pick_place import robot
from llmtamp.domains.pick_place.checks import SceneChecks
from llmtamp.domains.pick_place.model import ArmTraj, BaseConf, BaseTraj, Grasp, Pose, Scene, wrap
from llmtamp.geometry.motion import EDGE_STEP, EDGE_YAW_STEP, footprint_free, interpolate_path

_TOL = 1e-6
_T = TypeVar("_T")


@dataclass
class PlanState:
    """The world during a replay."""

    base: BaseConf
    poses: dict[str, Pose | None]
    held: tuple[str, Grasp] | None = None
    can_move: bool = True


class PlanViolation(Exception):
    """A plan step that breaks a constraint; `reason` is a SimResult reason."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason
        self.message = message


def _same_conf(a: BaseConf, b: BaseConf) -> bool:
    return abs(a.x - b.x) < _TOL and abs(a.y - b.y) < _TOL and abs(wrap(a.yaw - b.yaw)) < _TOL


def _same_pose(a: Pose, b: Pose) -> bool:
    return a.body == b.body and max(abs(a.x - b.x), abs(a.y - b.y), abs(a.z - b.z)) < _TOL and abs(
        wrap(a.yaw - b.yaw)
    ) < _TOL


def _same_grasp(a: Grasp, b: Grasp) -> bool:
    return a.body == b.body and a.kind == b.kind and abs(wrap(a.yaw - b.yaw)) < _TOL and abs(a.tool_z - b.tool_z) < _TOL


def _expect(kind: type[_T], value: object, what: str) -> _T:
    if not isinstance(value, kind):
        raise PlanViolation("invalid_action", f"{what} should be a {kind.__name__}, got {value!r}")
    return value


class Simulator:
    """Replays plans in a scene; `goal(state) -> message` returns '' when the goal holds."""

    def __init__(self, scene: Scene, goal: Callable[[PlanState, SceneChecks], str]):
        self.scene = scene
        self.checks = SceneChecks(scene)
        self.goal = goal

    def initial_state(self) -> PlanState:
        return PlanState(self.scene.base_start, dict(self.scene.initial))

    def __call__(self, plan: list[tuple[str, tuple]]) -> SimResult:
        state = self.initial_state()
        for i, step in enumerate(plan):
            try:
                name, args = step
                self.apply(state, str(name).lower(), tuple(args))
            except PlanViolation as v:
                return SimResult(False, i, v.reason, f"step {i} {_fmt(step)}: {v.message}")
            except (TypeError, ValueError) as exc:
                return SimResult(False, i, "invalid_action", f"step {i} {_fmt(step)}: malformed action ({exc})")
        unmet = self.goal(state, self.checks)
        if unmet:
            return SimResult(False, len(plan), "goal", f"after {len(plan)} steps the goal does not hold: {unmet}")
        return SimResult(True)

    # ------------------------------------------------------------------ actions
    def apply(self, state: PlanState, name: str, args: tuple) -> None:
        if name == "move_base" and len(args) == 3:
            self._move(state, *args)
        elif name in ("pick", "place") and len(args) == 6:
            self._manipulate(state, name, *args)
        else:
            raise PlanViolation("invalid_action", f"unknown action {name} with {len(args)} arguments")

    def _move(self, state: PlanState, q1: object, q2: object, traj: object) -> None:
        q1, q2 = _expect(BaseConf, q1, "q1"), _expect(BaseConf, q2, "q2")
        traj = _expect(BaseTraj, traj, "the base trajectory")
        if not state.can_move:
            raise PlanViolation("precondition", "the base may move only once between manipulations (CanMove is false)")
        if not _same_conf(state.base, q1):
            raise PlanViolation("precondition", f"the base is at {state.base!r}, not at {q1!r}")
        path = np.asarray(traj.path, dtype=float)
        if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
            raise PlanViolation("invalid_action", "the base trajectory has no waypoints")
        if not (_same_conf(BaseConf(*path[0]), q1) and _same_conf(BaseConf(*path[-1]), q2)):
            raise PlanViolation("invalid_action", f"the base trajectory does not run from {q1!r} to {q2!r}")
        dense = interpolate_path(path, step=EDGE_STEP, yaw_step=EDGE_YAW_STEP)
        free = footprint_free(robot.FOOTPRINT, self.scene.fixed, self.scene.limits, dense)
        if not np.all(free):
            bad = BaseConf(*dense[int(np.argmin(free))])
            xmin, ymin, xmax, ymax = self.scene.limits
            if not (xmin <= bad.x <= xmax and ymin <= bad.y <= ymax):
                raise PlanViolation("out_of_bounds", f"the base leaves the limits at {bad!r}")
            hits = self.checks.fixed_hits(robot.footprint_at(bad), None)
            raise PlanViolation("collision", f"the base footprint hits {', '.join(hits)} at {bad!r}")
        state.base = q2
        state.can_move = False

    def _manipulate(self, state: PlanState, name: str, arm: object, body: object, pose: object, grasp: object,
                    base: object, traj: object) -> None:
        if body not in self.scene.blocks:
            raise PlanViolation("invalid_action", f"unknown block {body!r}")
        pose, grasp = _expect(Pose, pose, "the pose"), _expect(Grasp, grasp, "the grasp")
        base, traj = _expect(BaseConf, base, "the base conf"), _expect(ArmTraj, traj, "the arm trajectory")
        block = self.scene.blocks[body]
        if pose.body != body or grasp.body != body:
            raise PlanViolation("invalid_action", f"the pose or grasp belongs to another block than {body}")
        if grasp.kind != self.scene.grasp_kind:
            raise PlanViolation("invalid_action", f"{grasp.kind} grasps are not available in this domain")
        if not (traj.body == body and _same_pose(traj.pose, pose) and _same_grasp(traj.grasp, grasp)
                and _same_conf(traj.base, base)):
            raise PlanViolation("invalid_action", "the arm trajectory was made for another pose, grasp or base conf")
        if not _same_conf(state.base, base):
            raise PlanViolation("precondition", f"the base is at {state.base!r}, not at {base!r}")
        if name == "pick":
            current = state.poses.get(body)
            if state.held is not None:
                raise PlanViolation("precondition", f"the hand already holds {state.held[0]}")
            if current is None or not _same_pose(current, pose):
                raise PlanViolation("precondition", f"{body} is not at {pose!r}")
        else:
            if state.held is None or state.held[0] != body or not _same_grasp(state.held[1], grasp):
                raise PlanViolation("precondition", f"the hand does not hold {body} with {grasp!r}")
        surface = self.checks.supporting_surface(body, pose)
        if surface is None:
            raise PlanViolation("not_stable", f"{body} at {pose!r} does not rest on any surface")
        if not self.checks.base_free(base):
            raise PlanViolation("collision", f"the base footprint at {base!r} hits a fixed body")
        why = robot.reachable(base, robot.tool_frame(pose, grasp))
        if why:
            raise PlanViolation("not_reachable", f"{body} cannot be reached from {base!r}: {why}")
        others = self.checks.block_boxes(state.poses, skip=body)
        if name == "place":
            hit = self.checks.names_hit(self.checks.block_set(body, pose), others)
            if hit:
                raise PlanViolation("collision", f"{body} placed at {pose!r} collides with {', '.join(hit)}")
            hit = self.checks.fixed_hits(self.checks.block_set(body, pose), surface)
            if hit:
                raise PlanViolation("collision", f"{body} placed at {pose!r} collides with {', '.join(hit)}")
        approach = robot.approach_sweep(block, pose, grasp)
        for what, boxes, against in (
            ("the gripper approach", approach, self.checks.fixed_except(surface)),
            ("the gripper approach", approach, others),
        ):
            hit = self.checks.names_hit(boxes, against)
            if hit:
                raise PlanViolation("collision", f"{what} to {body} collides with {', '.join(hit)}")
        rebuilt = robot.arm_trajectory(block, pose, grasp, base)
        for what, boxes, against in (
            ("the arm", rebuilt.robot, self.scene.fixed),
            ("the held block", rebuilt.held, self.checks.fixed_except(surface)),
            ("the arm", rebuilt.robot, others),
            ("the held block", rebuilt.held, others),
        ):
            hit = self.checks.names_hit(boxes, against)
            if hit:
                raise PlanViolation("collision", f"{what} moving to {body} collides with {', '.join(hit)}")
        if name == "pick":
            state.poses[body] = None
            state.held = (body, grasp)
        else:
            state.poses[body] = pose
            state.held = None
        state.can_move = True


def _fmt(step: tuple[str, tuple]) -> str:
    try:
        name, args = step
        return f"{name}({', '.join(repr(a) for a in args)})"
    except (TypeError, ValueError):
        return repr(step)
