"""What an LLM sampler sees and how its answers are checked in Rovers.

The request names the rover, where it starts, and the target with its position (the reference never told the
model its target). An answer (x, y[, theta]) becomes the stream's outputs (conf, ray); theta defaults to facing
the target. The check is the engineered sampler's own (`RoverGeometry.check_conf`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from llmtamp.domains.base import LlmSamplerSpec, SamplerCheck
from llmtamp.domains.rovers import scene as S
from llmtamp.domains.rovers.checks import RoverGeometry
from llmtamp.domains.rovers.streams import IMAGE_RANGE, facing_conf, out_of_reach
from llmtamp.domains.rovers.values import Conf, Ray
from llmtamp.geometry.shapes import Box


def _box_text(name: str, box: Box) -> str:
    return (
        f"{name}: centre ({box.x:.3f}, {box.y:.3f}), size {2 * box.hx:.3f} x {2 * box.hy:.3f}, yaw {box.yaw:.2f}, "
        f"z {box.z0:.2f}-{box.z1:.2f}"
    )


def geometry_text(scene: S.RoverScene) -> str:
    """The fixed scene for prompts: every box, the rocks, the rovers' starts, camera and ranges."""
    lines = [
        f"Floor: x and y in [-{S.LIMIT}, {S.LIMIT}] m. Boxes are oriented rectangles with a height range (z, m).",
        "Obstacles for the rovers (rovers drive over rocks):",
    ]
    lines += ["  " + _box_text(n, b) for n, b in zip(scene.fixed.names, scene.fixed)]
    lines.append("Rocks (type):")
    lines += [f"  {_box_text(n, b)} ({scene.rock_type[n]})" for n, b in scene.rocks.items()]
    lines.append(
        f"Rovers: base disc radius {S.ROVER_RADIUS:.3f} m (z up to {S.ROVER_DISC_Z[1]:.3f}), body up to "
        f"{S.ROVER_PLATE_Z[1]:.2f} m high."
    )
    lines += [f"  {v} starts at ({q[0]:.2f}, {q[1]:.2f}, theta {q[2]:.2f})" for v, q in scene.starts.items()]
    lines.append(
        f"Camera: {S.CAMERA_HEIGHT:.2f} m above the floor, looking along theta, field of view "
        f"{math.degrees(S.CAMERA_HFOV):.0f} x {math.degrees(S.CAMERA_VFOV):.1f} deg, depth {S.CAMERA_DEPTH} m. "
        f"Imaging range {IMAGE_RANGE} m, communication range {S.COM_RANGE} m. Only objects taller than the "
        f"camera's line of sight (posts, lander, objectives, rovers) block it; 0.1 m walls, divider and mounds do not."
    )
    return "\n".join(lines)


def _request(geometry: RoverGeometry, stream: str) -> Callable[[tuple], str]:
    scene = geometry.scene

    def describe(inputs: tuple) -> str:
        rover, target = inputs
        start = scene.starts[rover]
        box = scene.target_box(target)
        blockers = "posts, the lander or other objectives" if stream == "obj-inv-visible" else "posts or objectives"
        if stream == "obj-inv-visible":
            what = (
                f"image objective {target} at ({box.x:.3f}, {box.y:.3f}) (a {2 * box.hx:.2f} m box, z "
                f"{box.z0:.2f}-{box.z1:.2f}, on {scene.objective_mound[target]}). The whole objective must fit in the "
                f"field of view, so stand about 0.65-{IMAGE_RANGE} m from it"
            )
        else:
            what = (
                f"send data to the lander at ({box.x:.3f}, {box.y:.3f}) along a thin ray at the camera height, within "
                f"{S.COM_RANGE} m of it"
            )
        return (
            f"Give a base configuration (x, y, theta) for rover {rover}, which starts at ({start[0]:.2f}, "
            f"{start[1]:.2f}, {start[2]:.2f}), from which it can {what}. theta is the heading in radians; omit it to "
            f"face the target. The base must be inside the floor, clear of every obstacle by {S.PLAN_MARGIN} m, "
            f"reachable by driving from the start, and the sight line must not pass through {blockers}."
        )

    return describe


def _make_value(geometry: RoverGeometry, kind: str) -> Callable[[tuple, dict[str, float]], tuple]:
    def make(inputs: tuple, answer: dict[str, float]) -> tuple:
        rover, target = inputs
        box = geometry.scene.target_box(target)
        x, y = float(answer["x"]), float(answer["y"])
        if "theta" in answer and answer["theta"] is not None:
            conf = Conf(rover, np.array([x, y, float(answer["theta"])]))
        else:
            conf = facing_conf(rover, (box.x, box.y), x, y)
        ray = geometry.sight_line(rover, target, conf)[0] if all(map(math.isfinite, conf.q)) else None
        return conf, ray if ray is not None else Ray(rover, target, kind, conf)

    return make


def _check(geometry: RoverGeometry) -> Callable[[tuple, tuple], SamplerCheck]:
    def check(inputs: tuple, outputs: tuple) -> SamplerCheck:
        rover, target = inputs
        if len(outputs) != 2 or not isinstance(outputs[0], Conf) or not isinstance(outputs[1], Ray):
            return SamplerCheck(False, "format", "expected a configuration and a ray")
        conf, ray = outputs
        if conf.rover != rover or ray.target != target:
            return SamplerCheck(False, "format", f"the value is not for {rover} and {target}")
        return geometry.check_conf(rover, conf, target)[1]

    return check


def _aabb_text(name: str, box: Box) -> str:
    x0, y0, x1, y1 = box.aabb()
    return f"{name}: (({x0:.3f}, {y0:.3f}), ({x1:.3f}, {y1:.3f}))"


def reference_scene(scene: S.RoverScene, max_range: float) -> str:
    """What the reference's rover sampler put in its system prompt: the range and the fixed obstacles' AABBs."""
    lines = [f"Maximum distance from the rover to the target: {max_range:g}.",
             "Fixed obstacles ((lower_x, lower_y), (upper_x, upper_y)):"]
    lines += ["  " + _aabb_text(n, b) for n, b in zip(scene.fixed.names, scene.fixed)]
    return "\n".join(lines)


def _reference_request(scene: S.RoverScene, max_range: float) -> Callable[[tuple], str]:
    """The reference's request facts (base limits, target point, range), plus where the rover starts: as with the
    target (which the reference's `{target_point}` bug never told), a position's room is otherwise a guess."""
    def describe(inputs: tuple) -> str:
        rover, target = inputs
        box = scene.target_box(target)
        start = scene.starts[rover]
        return (
            f"The base of rover {rover} can only be placed within x in [-{S.LIMIT}, {S.LIMIT}], y in "
            f"[-{S.LIMIT}, {S.LIMIT}], theta in [-pi, pi].\n"
            f"{rover} starts at ({start[0]:.2f}, {start[1]:.2f}).\n"
            f"Target point: ({box.x:.3f}, {box.y:.3f}, {(box.z0 + box.z1) / 2:.3f}) ({target}); the base must be "
            f"within {max_range:g} of it"
        )

    return describe


def verbatim_scene(scene: S.RoverScene, max_range: float) -> str:
    """The reference's system-prompt scene as its code sent it: the fixed obstacles' AABBs by index, unnamed."""
    lines = [f"Maximum distance from the rover to the target: {max_range:g}.",
             "Fixed obstacles ((lower_x, lower_y), (upper_x, upper_y)):"]
    lines += ["  " + _aabb_text(str(i), b) for i, b in enumerate(scene.fixed)]
    return "\n".join(lines)


def _verbatim_request(max_range: float) -> Callable[[tuple], str]:
    """The reference's request as its code sent it: the base limits and the range, the target left as the
    literal placeholder `{target_point}` (a plain string where an f-string was meant), no rover and no start."""
    def describe(inputs: tuple) -> str:
        return (
            f"The base can only be placed within x in [-{S.LIMIT}, {S.LIMIT}], y in [-{S.LIMIT}, {S.LIMIT}], "
            "theta in [-pi, pi].\n"
            "Target point: {target_point}; the base must be within " f"{max_range:g} of it"
        )

    return describe


def _exhausted(geometry: RoverGeometry, max_range: float) -> Callable[[tuple], bool]:
    """The engineered sampler's own test: a target out of the rover's reach has no value to ask for."""
    def exhausted(inputs: tuple) -> bool:
        rover, target = inputs
        return out_of_reach(geometry, rover, target, max_range)

    return exhausted


def llm_samplers(geometry: RoverGeometry) -> dict[str, LlmSamplerSpec]:
    """Specs for the two streams the POSES component may replace."""
    scene = geometry.scene
    return {
        stream: LlmSamplerSpec(
            stream=stream,
            describe_request=_request(geometry, stream),
            answer_fields=("x", "y", "theta"),
            make_value=_make_value(geometry, kind),
            check=_check(geometry),
            task="sight",
            reference_request=_reference_request(scene, reach),
            reference_scene=reference_scene(scene, reach),
            verbatim_request=_verbatim_request(reach),
            verbatim_scene=verbatim_scene(scene, reach),
            request_size=size,
            exhausted=_exhausted(geometry, reach),
        )
        for stream, kind, reach, size in (("obj-inv-visible", "image", IMAGE_RANGE, "imaging_per_request"),
                                          ("com-inv-visible", "com", S.COM_RANGE, "communication_per_request"))
    }
