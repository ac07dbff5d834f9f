"""The pick-and-place scene model and its continuous values (DOMAINS.md, "Pick-and-place domain").

Values (poses, grasps, base confs, trajectories) are plain classes with identity equality, since the engine
interns them by identity and prints plans with their short ``repr``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from llmtamp.geometry.shapes import Box, BoxSet

TABLE_SIZE = (0.6, 1.2)
TABLE_TOP = 0.73
TABLE_SLAB = 0.03
TABLE_LEG_RADIUS = 0.015
POSE_LIFT = 5e-4  # placements float this far above the surface (touching is contact, not collision)
STABLE_Z_TOL = 0.01  # a resting block's bottom is within 1 cm above its surface


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Surface:
    """A horizontal region blocks can rest on; `box` is its slab (top at box.z1)."""

    name: str
    box: Box
    color: str

    @property
    def top(self) -> float:
        return self.box.z1


@dataclass(frozen=True)
class Block:
    name: str
    size: tuple[float, float, float]
    color: str
    type: str | None = None

    def box_at(self, x: float, y: float, z: float, yaw: float) -> Box:
        sx, sy, sz = self.size
        return Box(x, y, yaw, sx / 2, sy / 2, z - sz / 2, z + sz / 2)


@dataclass(eq=False)
class Pose:
    """A block pose: centre (x, y, z) and yaw; `surface` names what it was sampled on (None if unknown)."""

    body: str
    x: float
    y: float
    z: float
    yaw: float
    surface: str | None = None

    @property
    def frame(self) -> tuple[float, float, float, float]:
        return (self.x, self.y, self.z, self.yaw)

    def __repr__(self) -> str:
        return f"p({self.x:.2f},{self.y:.2f},{self.yaw:.2f})"


@dataclass(eq=False)
class Grasp:
    """A grasp in the block's frame: tool yaw and height of the tool point above the block centre.

    Top grasps: fingers close along the tool frame's x axis, gripper pointing down. Side grasps: the gripper
    points along the tool frame's x axis (it approaches the block face opposite to that direction).
    """

    body: str
    kind: str  # "top" | "side"
    yaw: float
    tool_z: float
    label: str

    @property
    def frame(self) -> tuple[float, float, float, float]:
        return (0.0, 0.0, self.tool_z, self.yaw)

    def __repr__(self) -> str:
        return f"g({self.kind},{self.label})"


@dataclass(eq=False)
class BaseConf:
    x: float
    y: float
    yaw: float

    @property
    def array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.yaw])

    def __repr__(self) -> str:
        return f"q({self.x:.2f},{self.y:.2f},{self.yaw:.2f})"


@dataclass(eq=False)
class ArmTraj:
    """The arm motion of one pick or place: tool frames carry -> approach -> grasp, and their swept volumes.

    `robot` holds the arm and gripper boxes along the whole path, `held` the block boxes (the block is attached
    on the carry side of the grasp in both directions, so one trajectory serves pick and place).
    """

    body: str
    pose: Pose
    grasp: Grasp
    base: BaseConf
    frames: np.ndarray  # (M, 4) tool frames, carry first, grasp last
    robot: BoxSet
    held: BoxSet

    @property
    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.frames[:, :3], axis=0), axis=1)))

    def __repr__(self) -> str:
        return f"at({self.body},{self.grasp.label},{len(self.frames)}wp)"


@dataclass(eq=False)
class BaseTraj:
    """A collision-free SE(2) path of the base footprint (waypoints, straight edges between them)."""

    start: BaseConf
    end: BaseConf
    path: np.ndarray  # (K, 3)

    @property
    def length(self) -> float:
        return float(np.sum(np.hypot(*np.diff(self.path[:, :2], axis=0).T))) if len(self.path) > 1 else 0.0

    def __repr__(self) -> str:
        return f"bt({self.length:.2f}m,{len(self.path)}wp)"


@dataclass
class Scene:
    """One generated pick-and-place problem: fixed geometry, blocks and their initial poses, the robot."""

    name: str
    surfaces: dict[str, Surface]
    fixed: BoxSet  # every fixed body (table slabs and legs, plates, walls), named
    fixed_colors: list[str]
    blocks: dict[str, Block]
    initial: dict[str, Pose]
    base_start: BaseConf
    limits: tuple[float, float, float, float]
    grasp_kind: str  # "top" | "side"
    stackable: list[tuple[str, str]]  # (block, surface) pairs blocks may be placed on
    view: tuple[float, float, float, float]  # drawing bounds
    zoom: tuple[float, float, float, float] | None = None  # a detail drawn under the main picture
    goal_text: str = ""
    notes: list[str] = field(default_factory=list)

    def block_box(self, body: str, pose: Pose) -> Box:
        return self.blocks[body].box_at(pose.x, pose.y, pose.z, pose.yaw)


def table_bodies(name: str, x: float, y: float) -> tuple[Surface, list[tuple[str, Box]]]:
    """A table as its top surface plus the slab and four legs as fixed bodies."""
    sx, sy = TABLE_SIZE
    slab = Box.from_size(x, y, sx, sy, TABLE_TOP - TABLE_SLAB, TABLE_TOP)
    legs = []
    r = TABLE_LEG_RADIUS
    for i, (ix, iy) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
        lx, ly = x + ix * (sx / 2 - r), y + iy * (sy / 2 - r)
        legs.append((f"{name}_leg{i}", Box.from_size(lx, ly, 2 * r, 2 * r, 0.0, TABLE_TOP - TABLE_SLAB)))
    return Surface(name, slab, "burlywood"), [(name, slab), *legs]
