"""The PR2 stand-in: base footprint, parallel gripper, grasps, reach model, and the swept volumes of its motions.

Frames are ``(x, y, z, yaw)``. The tool frame sits at the tool point; a block held in grasp ``g`` has its centre
at ``(0, 0, -g.tool_z)`` in the tool frame, rotated by ``-g.yaw``. The arm is one straight link from the shoulder
to the back of the wrist, swept as a staircase of boxes (``geometry.swept.link``).
"""

from __future__ import annotations

import math

import numpy as np

from llmtamp.domains.pick_place.model import ArmTraj, BaseConf, Block, Grasp, Pose, wrap
from llmtamp.geometry.shapes import Box, BoxSet
from llmtamp.geometry.swept import compose, interpolate, lift, link, place, sweep

BASE_SIZE = 0.67
BASE_HEIGHT = 1.4
FOOTPRINT = BoxSet.from_boxes([Box.from_size(0.0, 0.0, BASE_SIZE, BASE_SIZE, 0.0, BASE_HEIGHT)], names=["base"])

REACH = (0.4, 0.9)  # planar distance from the base centre to the tool point
HEADING_WEDGE = 0.5  # the tool must lie within this angle of the base heading
HEIGHT_BAND = (0.4, 1.3)  # tool heights the arm can reach
BASE_YAW_NOISE = 0.3  # base heading sampled within this of the bearing to the target
SIDE_BEARING_NOISE = 0.6  # side grasps: the arm reaches roughly along the gripper's pointing direction

SHOULDER = (0.10, 0.0, 1.10)  # base frame
CARRY = (0.35, 0.0, 1.10, 0.0)  # tool frame in the base frame ("top holding" / "side holding")
ARM_WIDTH = 0.08

APPROACH_DISTANCE = 0.13
GRASP_DEPTH = 0.03  # tool point below the block top
FINGER_SPAN = 0.09  # open gap between the pads
FINGER_THICKNESS = 0.02
FINGER_WIDTH = 0.03
FINGER_LENGTH = 0.075

_PAD = FINGER_SPAN / 2 + FINGER_THICKNESS / 2  # finger centre offset from the tool axis
_PALM_SPAN = FINGER_SPAN + 2 * FINGER_THICKNESS


def _top_gripper() -> tuple[BoxSet, np.ndarray]:
    """Pointing down; fingers close along x; returns the parts and the wrist's back point (tool frame)."""
    f0, f1 = 0.0, FINGER_LENGTH
    parts = [
        Box.from_size(-_PAD, 0, FINGER_THICKNESS, FINGER_WIDTH, f0, f1),
        Box.from_size(_PAD, 0, FINGER_THICKNESS, FINGER_WIDTH, f0, f1),
        Box.from_size(0, 0, _PALM_SPAN, 0.05, f1, f1 + 0.02),
        Box.from_size(0, 0, 0.06, 0.06, f1 + 0.02, f1 + 0.12),
    ]
    return BoxSet.from_boxes(parts, ["finger", "finger", "palm", "wrist"]), np.array([0.0, 0.0, f1 + 0.12])


def _side_gripper() -> tuple[BoxSet, np.ndarray]:
    """Pointing along +x; fingers close along y, tips just past the block's far half."""
    tip = 0.03
    back = tip - FINGER_LENGTH
    h = FINGER_WIDTH / 2
    parts = [
        Box.from_size((tip + back) / 2, -_PAD, FINGER_LENGTH, FINGER_THICKNESS, -h, h),
        Box.from_size((tip + back) / 2, _PAD, FINGER_LENGTH, FINGER_THICKNESS, -h, h),
        Box.from_size(back - 0.01, 0, 0.02, _PALM_SPAN, -0.025, 0.025),
        Box.from_size(back - 0.07, 0, 0.10, 0.06, -0.03, 0.03),
    ]
    return BoxSet.from_boxes(parts, ["finger", "finger", "palm", "wrist"]), np.array([back - 0.12, 0.0, 0.0])


GRIPPERS = {"top": _top_gripper(), "side": _side_gripper()}
APPROACH = {  # retreat from the grasp, in the tool frame
    "top": np.array([0.0, 0.0, APPROACH_DISTANCE]),
    "side": np.array([-2.0, 0.0, 1.0]) / math.sqrt(5.0) * APPROACH_DISTANCE,
}


def grasps_for(block: Block, kind: str) -> list[Grasp]:
    """The 2 top or 4 side grasps of a box-shaped block (unshuffled; the stream shuffles)."""
    tool_z = block.size[2] / 2 - GRASP_DEPTH
    if kind == "top":
        return [Grasp(block.name, "top", 0.0, tool_z, "x"), Grasp(block.name, "top", math.pi / 2, tool_z, "y")]
    faces = {0.0: "-x", math.pi / 2: "-y", math.pi: "+x", -math.pi / 2: "+y"}  # face the gripper enters from
    return [Grasp(block.name, "side", yaw, tool_z, label) for yaw, label in faces.items()]


def tool_frame(pose: Pose, grasp: Grasp) -> tuple[float, float, float, float]:
    return compose(pose.frame, grasp.frame)


def held_block_local(block: Block, grasp: Grasp) -> BoxSet:
    """The held block in the tool frame."""
    sx, sy, sz = block.size
    c = -grasp.tool_z
    return BoxSet.from_boxes([Box(0.0, 0.0, -grasp.yaw, sx / 2, sy / 2, c - sz / 2, c + sz / 2)], [block.name])


def approach_frames(pose: Pose, grasp: Grasp, step: float = 0.01) -> np.ndarray:
    """Tool frames from the grasp out to the approach pose (grasp first)."""
    grasp_f = np.array(tool_frame(pose, grasp))
    c, s = math.cos(grasp_f[3]), math.sin(grasp_f[3])
    ax, ay, az = APPROACH[grasp.kind]
    app = grasp_f + np.array([c * ax - s * ay, s * ax + c * ay, az, 0.0])
    return interpolate(np.stack([grasp_f, app]), step=step)


def approach_sweep(block: Block, pose: Pose, grasp: Grasp) -> BoxSet:
    """Gripper plus held block along the approach path (what CFreeApproachPose tests)."""
    gripper, _ = GRIPPERS[grasp.kind]
    local = BoxSet.concat(gripper, held_block_local(block, grasp))
    ax, ay, az = APPROACH[grasp.kind]
    if ax == 0.0 and ay == 0.0:  # straight up: the union is exact with grown z-ranges
        return lift(local, tool_frame(pose, grasp), az)
    return sweep(local, approach_frames(pose, grasp))


def reachable(base: BaseConf, tool: tuple[float, float, float, float]) -> str:
    """'' when the tool frame is within the arm's reach from `base`, else why not."""
    dx, dy = tool[0] - base.x, tool[1] - base.y
    dist = math.hypot(dx, dy)
    if not REACH[0] <= dist <= REACH[1]:
        return f"tool {dist:.2f} m from the base centre (reach {REACH[0]}-{REACH[1]} m)"
    if abs(wrap(math.atan2(dy, dx) - base.yaw)) > HEADING_WEDGE:
        return "tool outside the arm's heading wedge"
    if not HEIGHT_BAND[0] <= tool[2] <= HEIGHT_BAND[1]:
        return f"tool height {tool[2]:.2f} m outside {HEIGHT_BAND}"
    return ""


def sample_bases(pose: Pose, grasp: Grasp, rng: np.random.Generator, count: int) -> np.ndarray:
    """`count` base confs (x, y, yaw) facing the grasp's tool point from within the reach annulus."""
    tx, ty, _, tyaw = tool_frame(pose, grasp)
    if grasp.kind == "side":
        bearing = tyaw + rng.uniform(-SIDE_BEARING_NOISE, SIDE_BEARING_NOISE, count)
    else:
        bearing = rng.uniform(-math.pi, math.pi, count)
    dist = rng.uniform(REACH[0], REACH[1], count)
    yaw = np.array([wrap(b) for b in bearing + rng.uniform(-BASE_YAW_NOISE, BASE_YAW_NOISE, count)])
    return np.column_stack([tx - dist * np.cos(bearing), ty - dist * np.sin(bearing), yaw])


def carry_frame(base: BaseConf) -> tuple[float, float, float, float]:
    return compose((base.x, base.y, 0.0, base.yaw), CARRY)


def arm_trajectory(block: Block, pose: Pose, grasp: Grasp, base: BaseConf) -> ArmTraj:
    """Tool path carry -> approach -> grasp with the arm, gripper and held block swept along it."""
    approach = approach_frames(pose, grasp)[::-1]  # approach first, grasp last
    carry = np.array(carry_frame(base))
    frames = np.concatenate([interpolate(np.stack([carry, approach[0]]), step=0.02)[:-1], approach])
    gripper, wrist_back = GRIPPERS[grasp.kind]
    robot_parts = sweep(gripper, frames)
    c, s = np.cos(frames[:, 3]), np.sin(frames[:, 3])
    wrist = np.column_stack(
        [
            frames[:, 0] + c * wrist_back[0] - s * wrist_back[1],
            frames[:, 1] + s * wrist_back[0] + c * wrist_back[1],
            frames[:, 2] + wrist_back[2],
        ]
    )
    shoulder = np.array(compose((base.x, base.y, 0.0, base.yaw), (*SHOULDER, 0.0))[:3])
    arm = link(shoulder, wrist, ARM_WIDTH, pieces=3, name="arm")
    held = sweep(held_block_local(block, grasp), frames)
    return ArmTraj(block.name, pose, grasp, base, frames, BoxSet.concat(robot_parts, arm), held)


def footprint_at(base: BaseConf) -> BoxSet:
    return place(FOOTPRINT, (base.x, base.y, 0.0, base.yaw))
