"""Top-down pictures of a Rovers scene, of a plan drawn on it, and a GIF with one frame per plan step."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from llmtamp.domains.drawing import Canvas, write_gif
from llmtamp.domains.rovers import scene as S
from llmtamp.domains.rovers.values import Conf, Ray, Trajectory
from llmtamp.geometry.shapes import Box, Disc
from llmtamp.geometry.turn_drive_turn import densify

ROVER_COLORS = {"v0": "crimson", "v1": "forestgreen"}
GIF_WIDTH_PX = 560  # GIF frames are quantized one by one; smaller frames keep writing a long plan quick
_BOUNDS = (-S.LIMIT - 0.1, -S.LIMIT - 0.1, S.LIMIT + 0.1, S.LIMIT + 0.1)


def _scene_canvas(scene: S.RoverScene, title: str, width_px: int = 820) -> Canvas:
    canvas = Canvas(_BOUNDS, width_px=width_px, title=title)
    for box, name in zip(scene.fixed, scene.fixed.names):
        if name.startswith("wall") or name == "divider":
            canvas.box(box, "silver", outline="gray")
        elif name.startswith("mound"):
            canvas.box(box, "tan", outline="peru")
    for name, rock in scene.rocks.items():
        canvas.box(rock, "black" if scene.rock_type[name] == "stone" else "saddlebrown", outline=None)
        canvas.text(rock.x, rock.y - 0.12, name, color="dimgray")
    canvas.box(scene.lander, "orange", label="lander")
    for post in scene.posts.values():
        canvas.box(post, "dimgray", outline="black")
    for name, obj in scene.objectives.items():
        canvas.box(obj, "royalblue", outline="navy")
        canvas.text(obj.x, obj.y - 0.15, name, color="navy")
    canvas.caption("posts/lander block sight lines; walls, divider, mounds (0.1 m) do not")
    return canvas


def _rover(canvas: Canvas, rover: str, q: np.ndarray, alpha: float = 1.0) -> None:
    color = ROVER_COLORS.get(rover, "purple")
    c, s = math.cos(q[2]), math.sin(q[2])
    plate = Box(q[0] + S.ROVER_PLATE_OFFSET * c, q[1] + S.ROVER_PLATE_OFFSET * s, float(q[2]), *S.ROVER_PLATE_HALF, *S.ROVER_PLATE_Z)
    canvas.disc(Disc(float(q[0]), float(q[1]), S.ROVER_RADIUS, *S.ROVER_DISC_Z), color, alpha=0.35 * alpha)
    canvas.box(plate, None, outline=color)
    canvas.heading(float(q[0]), float(q[1]), float(q[2]), 0.3, color)


def _ray(canvas: Canvas, ray: Ray) -> None:
    color = ROVER_COLORS.get(ray.rover, "purple")
    if ray.kind == "image" and ray.pyramid is not None:
        canvas.polygon(_hull(ray.outline()), color, outline=color, alpha=0.18)
    else:
        canvas.polyline(ray.outline(), color, width=1)


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of a few planar points, for drawing a pyramid's outline."""
    pts = sorted(map(tuple, np.asarray(points, dtype=float)))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq: Iterable[tuple[float, ...]]) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []
        for p in seq:
            while len(out) >= 2 and (out[-1][0] - out[-2][0]) * (p[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0]) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _legend(canvas: Canvas, scene: S.RoverScene, plan: list[tuple[str, tuple]] | None) -> None:
    """Say what each mark is: the rovers' starts, the scene's bodies and, with a plan, its marks."""
    entries: list[tuple] = [("box", f"{v} at the start", ROVER_COLORS.get(v, "purple")) for v in scene.starts]
    entries += [("box", "objective (to image)", "royalblue", "navy"), ("box", "stone", "black"),
                ("box", "soil", "saddlebrown"), ("box", "lander (to send to)", "orange"),
                ("box", "post (blocks sight)", "dimgray"), ("box", "mound", "tan", "peru")]
    if plan is not None:
        entries += [("line", "drive path (rover's colour)", "dimgray"),
                    ("box", "camera view / sight line", (128, 128, 128, 90), "gray")]
    canvas.legend(entries)


def _step_text(step: tuple[str, tuple]) -> str:
    name, args = step
    return f"{name}({', '.join(a if isinstance(a, str) else repr(a) for a in args)})"


def render_scene(scene: S.RoverScene, path: str | Path, plan: list[tuple[str, tuple]] | None = None) -> Path:
    """PNG of the scene at the start; with a plan, its base paths, view cones and com rays drawn on top."""
    canvas = _scene_canvas(scene, f"rovers-{scene.k}  seed {scene.seed}" + ("" if plan is None else f"  plan: {len(plan)} steps"))
    for name, args in plan or []:
        for a in args:
            if isinstance(a, Trajectory):
                pts = densify(a.waypoints, 0.05, 10.0)[:, :2]
                canvas.polyline(pts, ROVER_COLORS.get(a.rover, "purple"), width=2, arrow=True)
            elif isinstance(a, Ray) and name in ("take_image", "send_image", "send_analysis"):
                _ray(canvas, a)
    for v, q in scene.starts.items():
        _rover(canvas, v, q)
        canvas.text(q[0], q[1] - 0.3, v, color=ROVER_COLORS.get(v, "purple"))
    _legend(canvas, scene, plan)
    return canvas.save(path)


def render_plan_gif(scene: S.RoverScene, path: str | Path, plan: list[tuple[str, tuple]]) -> Path:
    """GIF: the start, then the state after every plan step with that step's motion or sight line drawn."""
    confs = {v: q.copy() for v, q in scene.starts.items()}
    frames = []

    def frame(title: str, step: tuple[str, tuple] | None) -> None:
        canvas = _scene_canvas(scene, title, GIF_WIDTH_PX)
        if step is not None:
            canvas.caption(_step_text(step))
            for a in step[1]:
                if isinstance(a, Trajectory):
                    canvas.polyline(densify(a.waypoints, 0.05, 10.0)[:, :2], ROVER_COLORS.get(a.rover, "purple"), arrow=True)
                elif isinstance(a, Ray):
                    _ray(canvas, a)
        for v, q in confs.items():
            _rover(canvas, v, q)
        frames.append(canvas.image())

    frame(f"rovers-{scene.k} seed {scene.seed}: start", None)
    for i, step in enumerate(plan):
        name, args = step
        if name == "move" and isinstance(args[-1], Conf):
            confs[args[0]] = args[-1].q.copy()
        frame(f"step {i + 1}/{len(plan)}: {name}", step)
    return write_gif(path, frames)
