"""Turn a pick-and-place `Scene` into a `DomainInstance`: PDDLStream problem, streams, checks, text, pictures."""

from __future__ import annotations

import math
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import numpy as np

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.domains.base import DomainInstance, LlmSamplerSpec, SamplerCheck
from llmtamp.domains.pick_place import robot
from llmtamp.domains.pick_place.checks import SceneChecks
from llmtamp.domains.pick_place.model import (
    POSE_LIFT,
    ArmTraj,
    BaseConf,
    BaseTraj,
    Block,
    Grasp,
    Pose,
    Scene,
    Surface,
)
from llmtamp.domains.pick_place.render import render_plan_gif, render_scene
from llmtamp.domains.pick_place.simulate import PlanState, Simulator
from llmtamp.domains.pick_place.streams import STREAM_INFO, PickPlaceStreams
from llmtamp.errors import ConfigError
from llmtamp.geometry.shapes import Box, box_box_overlap, rotated_half_extent

ARM = "left"

GoalCheck = Callable[[PlanState, SceneChecks], str]


def _read(name: str) -> str:
    return resources.files("llmtamp.domains.pick_place").joinpath(name).read_text()


def initial_facts(scene: Scene) -> list[tuple]:
    q0 = scene.base_start
    init: list[tuple] = [
        ("Arm", ARM),
        ("HandEmpty", ARM),
        ("AConf", ARM, "carry"),
        ("AtAConf", ARM, "carry"),
        ("CanMove",),
        ("BConf", q0),
        ("AtBConf", q0),
    ]
    checks = SceneChecks(scene)
    for body, block in scene.blocks.items():
        p0 = scene.initial[body]
        init += [("Graspable", body), ("Pose", body, p0), ("AtPose", body, p0)]
        if block.type:
            init.append(("Type", body, block.type))
        for surface in scene.surfaces:
            if checks.support(body, surface, p0).ok:
                init.append(("Supported", body, p0, surface))
    init += [("Stackable", body, surface) for body, surface in scene.stackable]
    return init


def geometry_text(scene: Scene) -> str:
    """The fixed geometry as compact text for prompts (2D boxes as centre, size, yaw; heights as z ranges)."""
    lines = [
        "Units: metres and radians; x, y are horizontal, z is up. Boxes: centre (x, y), size sx x sy, yaw.",
        "Surfaces (a block rests on one when its whole footprint lies inside the surface rectangle):",
    ]
    for name, s in scene.surfaces.items():
        b = s.box
        lines.append(f"  {name}: centre ({b.x:.3f}, {b.y:.3f}), size {2 * b.hx:.3f} x {2 * b.hy:.3f}, top z={s.top:.3f}")
    surfaces = set(scene.surfaces)
    obstacles = [b for b, n in zip(scene.fixed, scene.fixed.names) if n not in surfaces and "_leg" not in n]
    names = [n for n in scene.fixed.names if n not in surfaces and "_leg" not in n]
    if obstacles:
        lines.append("Fixed obstacles:")
        for n, b in zip(names, obstacles):
            lines.append(
                f"  {n}: centre ({b.x:.3f}, {b.y:.3f}), size {2 * b.hx:.3f} x {2 * b.hy:.3f}, yaw {b.yaw:.2f}, "
                f"z [{b.z0:.3f}, {b.z1:.3f}]"
            )
    lines.append("Blocks (size sx x sy x sz; initial pose x, y, yaw):")
    for body, block in scene.blocks.items():
        p = scene.initial[body]
        kind = f", type {block.type}" if block.type else ""
        lines.append(
            f"  {body}: {block.size[0]:.2f} x {block.size[1]:.2f} x {block.size[2]:.2f} ({block.color}{kind}), "
            f"at ({p.x:.3f}, {p.y:.3f}), yaw {p.yaw:.2f}"
        )
    q = scene.base_start
    xmin, ymin, xmax, ymax = scene.limits
    outer = robot.FINGER_SPAN / 2 + robot.FINGER_THICKNESS
    lines += [
        f"Robot: square base {robot.BASE_SIZE} x {robot.BASE_SIZE} at ({q.x:.2f}, {q.y:.2f}), yaw {q.yaw:.2f}; base "
        f"limits x in [{xmin}, {xmax}], y in [{ymin}, {ymax}]; arm reach {robot.REACH[0]}-{robot.REACH[1]} m "
        "in front of the base.",
        f"Grasps: {scene.grasp_kind} only; the open fingers reach {outer:.3f} m from the block centre along the "
        f"grasp axis and {robot.GRASP_DEPTH} m below its top, so neighbours need clearance there.",
    ]
    return "\n".join(lines)


def describe_value(value: object) -> str:
    """Compact text for a continuous value (trajectories by their endpoints and length)."""
    if isinstance(value, Pose):
        where = f" on {value.surface}" if value.surface else ""
        return f"{value.body} at x={value.x:.3f} y={value.y:.3f} z={value.z:.3f} yaw={value.yaw:.2f}{where}"
    if isinstance(value, Grasp):
        axis = "fingers along the block's " + value.label if value.kind == "top" else f"entering from face {value.label}"
        return f"{value.kind} grasp of {value.body} ({axis})"
    if isinstance(value, BaseConf):
        return f"base at x={value.x:.2f} y={value.y:.2f} yaw={value.yaw:.2f}"
    if isinstance(value, ArmTraj):
        return (
            f"arm motion for {value.body} ({value.grasp.kind} {value.grasp.label}) at base {value.base!r}: carry -> "
            f"approach -> grasp, {value.length:.2f} m"
        )
    if isinstance(value, BaseTraj):
        return f"base path {value.start!r} -> {value.end!r}, {value.length:.2f} m, {len(value.path)} waypoints"
    return repr(value)


def pose_sampler_spec(scene: Scene, checks: SceneChecks) -> LlmSamplerSpec:
    """How an LLM-proposed (x, y, yaw) becomes a pose, and the sample-pose checks it must pass."""

    def describe(inputs: tuple) -> str:
        body, surface = inputs
        b, s = scene.blocks[body], scene.surfaces[surface].box
        return (
            f"a pose for block {body} ({b.size[0]:.2f} x {b.size[1]:.2f} x {b.size[2]:.2f}) resting on {surface} "
            f"(centre ({s.x:.3f}, {s.y:.3f}), size {2 * s.hx:.3f} x {2 * s.hy:.3f}): give its centre x, y and its "
            "yaw in radians; the whole footprint must lie on the surface, clear of fixed obstacles"
        )

    def make_value(inputs: tuple, answer: dict[str, float]) -> tuple:
        body, surface = inputs
        z = scene.surfaces[surface].top + scene.blocks[body].size[2] / 2 + POSE_LIFT
        return (Pose(body, float(answer["x"]), float(answer["y"]), z, float(answer["yaw"]), surface),)

    def check(inputs: tuple, outputs: tuple) -> SamplerCheck:
        body, surface = inputs
        (pose,) = outputs
        if not isinstance(pose, Pose) or pose.body != body:
            return SamplerCheck(False, "format", f"expected a pose of {body}, got {pose!r}")
        return checks.check_pose(body, surface, pose)

    def reference_request(inputs: tuple) -> str:
        body, surface = inputs
        x0, y0, x1, y1 = scene.surfaces[surface].box.aabb()
        sx, sy = scene.blocks[body].size[:2]
        return (
            "Surfaces ((lower_x, lower_y), (upper_x, upper_y)):\n"
            f"0: {surface} (({x0:.3f}, {y0:.3f}), ({x1:.3f}, {y1:.3f}))\n"
            f"Object {body} extents (size_x, size_y): ({sx:.3f}, {sy:.3f})"
        )

    return LlmSamplerSpec("sample-pose", describe, ("x", "y", "yaw"), make_value, check, task="placement",
                          reference_request=reference_request)


def build_instance(
    scene: Scene,
    family: str,
    k: int,
    seed: int,
    algorithm: str,
    goal: tuple,
    goal_check: GoalCheck,
    rng: np.random.Generator,
) -> DomainInstance:
    """Everything the solver, the harness, the LLM planners and the pictures need for one scene."""
    streams = PickPlaceStreams(scene, rng, algorithm)
    problem = PDDLStreamProblem(
        domain_pddl=_read("domain.pddl"),
        stream_pddl=_read("stream.pddl"),
        stream_map=streams.stream_map(),
        init=initial_facts(scene),
        goal=goal,
    )
    simulator = Simulator(scene, goal_check)

    def render(path: str | Path, plan: list[tuple[str, tuple]] | None = None) -> Path:
        return render_scene(scene, path, plan)

    def render_gif(path: str | Path, plan: list[tuple[str, tuple]]) -> Path:
        return render_plan_gif(scene, path, plan)

    return DomainInstance(
        name=scene.name,
        family=family,
        k=k,
        seed=seed,
        problem=problem,
        stream_info=dict(STREAM_INFO),
        scene=scene,
        simulate=simulator,
        render=render,
        render_gif=render_gif,
        geometry_text=lambda: geometry_text(scene),
        llm_samplers={"sample-pose": pose_sampler_spec(scene, streams.checks)},
        describe_value=describe_value,
        streams=streams,
    )


def streams_of(instance: DomainInstance) -> PickPlaceStreams:
    """The stream object behind a pick-and-place instance (for scripted plans, tests and measurements)."""
    streams = instance.streams
    if not isinstance(streams, PickPlaceStreams):
        raise TypeError(f"{instance.name} is not a pick-and-place instance")
    return streams


def sample_initial_poses(
    scene_blocks: list[Block], surface: Surface, obstacles: list[Box], rng: np.random.Generator, clearance: float,
    tries: int = 2000,
) -> list[Pose]:
    """Place blocks one by one on `surface` (uniform yaw and xy as in sample-pose), each at least `clearance`
    (planar) from the obstacles and the blocks placed before it."""
    placed: list[Pose] = []
    taken = list(obstacles)
    s = surface.box
    for block in scene_blocks:
        sx, sy, sz = block.size
        for _ in range(tries):
            yaw = float(rng.uniform(-math.pi, math.pi))
            ex, ey = rotated_half_extent(sx / 2, sy / 2, yaw)
            x = float(rng.uniform(s.x - s.hx + ex, s.x + s.hx - ex))
            y = float(rng.uniform(s.y - s.hy + ey, s.y + s.hy - ey))
            z = surface.top + sz / 2 + POSE_LIFT
            box = block.box_at(x, y, z, yaw)
            if not any(box_box_overlap(box, other, clearance) for other in taken):
                placed.append(Pose(block.name, x, y, z, yaw, surface.name))
                taken.append(box)
                break
        else:
            raise ConfigError(f"cannot place {block.name} on {surface.name}: no room for {len(scene_blocks)} blocks")
    return placed
