"""Blocked: put any green block on the plate; the near one is walled in behind a red block (DOMAINS.md)."""

from __future__ import annotations

import numpy as np

from llmtamp.domains.base import DomainInstance
from llmtamp.domains.pick_place.checks import SceneChecks
from llmtamp.domains.pick_place.instance import build_instance, sample_initial_poses
from llmtamp.domains.pick_place.model import POSE_LIFT, BaseConf, Block, Pose, Scene, Surface, table_bodies
from llmtamp.domains.pick_place.simulate import PlanState
from llmtamp.errors import ConfigError
from llmtamp.geometry.shapes import Box, BoxSet

BLOCK_SIZE = (0.07, 0.07, 0.14)
PLATE_SIZE = 0.6
PLATE_THICKNESS = 0.001
WALL_HEIGHT = 0.14
WALLS = {  # name: (x, y, sx, sy), standing on table1
    "wall1": (4.65, 0.30, 0.01, 0.30),
    "wall2": (4.575, 0.45, 0.15, 0.01),
    "wall3": (4.575, 0.15, 0.15, 0.01),
}
GREEN1_XY = (4.5, 0.30)
RED_XY = (4.35, 0.30)
FAR_CLEARANCE = 0.01
BASE_START = (2.5, 0.0, 0.0)
LIMIT = 5.0


def make_scene(k: int, rng: np.random.Generator) -> Scene:
    if k < 0:
        raise ConfigError(f"blocked needs k >= 0 far blocks, got {k}")
    table1, parts1 = table_bodies("table1", 4.5, 0.0)
    table2, parts2 = table_bodies("table2", -4.5, 0.0)
    top = table1.top
    plate_box = Box.from_size(4.5, -0.3, PLATE_SIZE, PLATE_SIZE, top, top + PLATE_THICKNESS)
    walls = [(n, Box.from_size(x, y, sx, sy, top, top + WALL_HEIGHT)) for n, (x, y, sx, sy) in WALLS.items()]
    parts = [*parts1, *parts2, ("plate", plate_box), *walls]
    colors = ["burlywood" if n.startswith("table") else "limegreen" if n == "plate" else "dimgray" for n, _ in parts]
    z = top + BLOCK_SIZE[2] / 2 + POSE_LIFT
    green1 = Block("green1", BLOCK_SIZE, "royalblue", "green")
    red = Block("red", BLOCK_SIZE, "firebrick")
    far = [Block(f"green{i + 2}", BLOCK_SIZE, "seagreen", "green") for i in range(k)]
    initial = {
        "green1": Pose("green1", *GREEN1_XY, z, 0.0, "table1"),
        "red": Pose("red", *RED_XY, z, 0.0, "table1"),
    }
    initial.update({p.body: p for p in sample_initial_poses(far, table2, [], rng, FAR_CLEARANCE)})
    blocks = {b.name: b for b in (green1, red, *far)}
    surfaces = {"table1": table1, "table2": table2, "plate": Surface("plate", plate_box, "limegreen")}
    return Scene(
        name="blocked" if k == 1 else f"blocked-{k}",
        surfaces=surfaces,
        fixed=BoxSet.from_boxes([b for _, b in parts], [n for n, _ in parts]),
        fixed_colors=colors,
        blocks=blocks,
        initial=initial,
        base_start=BaseConf(*BASE_START),
        limits=(-LIMIT, -LIMIT, LIMIT, LIMIT),
        grasp_kind="side",
        stackable=[(b, s) for b in blocks for s in surfaces],
        view=(-5.2, -1.3, 5.2, 1.3),
        zoom=(3.9, -0.7, 5.1, 0.7),
        goal_text="goal: some green block on the plate",
    )


def goal_check(state: PlanState, checks: SceneChecks) -> str:
    scene = checks.scene
    greens = [b for b, blk in scene.blocks.items() if blk.type == "green"]
    if any((pose := state.poses.get(b)) is not None and checks.support(b, "plate", pose).ok for b in greens):
        return ""
    return "no green block is on the plate"


def make(k: int, seed: int, algorithm: str = "adaptive") -> DomainInstance:
    rng = np.random.default_rng(seed)
    scene = make_scene(k, rng)
    goal = ("exists", ["?g"], ("and", ("Type", "?g", "green"), ("On", "?g", "plate")))
    return build_instance(scene, "blocked", k, seed, algorithm, goal, goal_check, rng)
