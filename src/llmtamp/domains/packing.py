"""Packing(k): put k blue blocks from the table onto a small plate (DOMAINS.md, "Packing")."""

from __future__ import annotations

import numpy as np

from llmtamp.domains.base import DomainInstance
from llmtamp.domains.pick_place.checks import SceneChecks
from llmtamp.domains.pick_place.instance import build_instance, sample_initial_poses
from llmtamp.domains.pick_place.model import BaseConf, Block, Scene, Surface, table_bodies
from llmtamp.domains.pick_place.simulate import PlanState
from llmtamp.errors import ConfigError
from llmtamp.geometry.shapes import Box, BoxSet

PLATE_SIZE = 0.27
PLATE_THICKNESS = 0.001
BLOCK_SIZE = (0.07, 0.07, 0.10)
START_CLEARANCE = 0.05
BASE_START = (-1.0, 0.0, 0.0)
LIMIT = 2.5


def make_scene(k: int, rng: np.random.Generator) -> Scene:
    if k < 1:
        raise ConfigError(f"packing needs k >= 1 blocks, got {k}")
    table, table_parts = table_bodies("table", 0.0, 0.0)
    top = table.top
    plate_box = Box.from_size(0.0, 0.0, PLATE_SIZE, PLATE_SIZE, top, top + PLATE_THICKNESS)
    plate = Surface("plate", plate_box, "limegreen")
    blocks = [Block(f"b{i + 1}", BLOCK_SIZE, "royalblue") for i in range(k)]
    poses = sample_initial_poses(blocks, table, [plate_box], rng, START_CLEARANCE)
    parts = [*table_parts, ("plate", plate_box)]
    return Scene(
        name=f"packing-{k}",
        surfaces={"table": table, "plate": plate},
        fixed=BoxSet.from_boxes([b for _, b in parts], [n for n, _ in parts]),
        fixed_colors=["burlywood" if n.startswith("table") else "limegreen" for n, _ in parts],
        blocks={b.name: b for b in blocks},
        initial={p.body: p for p in poses},
        base_start=BaseConf(*BASE_START),
        limits=(-LIMIT, -LIMIT, LIMIT, LIMIT),
        grasp_kind="top",
        stackable=[(b.name, s) for b in blocks for s in ("table", "plate")],
        view=(-1.6, -1.2, 1.4, 1.2),
        goal_text=f"goal: all {k} blocks on the plate",
    )


def goal_check(state: PlanState, checks: SceneChecks) -> str:
    off = [b for b, p in state.poses.items() if p is None or not checks.support(b, "plate", p).ok]
    return f"not on the plate: {', '.join(off)}" if off else ""


def make(k: int, seed: int, algorithm: str = "adaptive") -> DomainInstance:
    rng = np.random.default_rng(seed)
    scene = make_scene(k, rng)
    goal = ("and", *[("On", b, "plate") for b in scene.blocks])
    return build_instance(scene, "packing", k, seed, algorithm, goal, goal_check, rng)
