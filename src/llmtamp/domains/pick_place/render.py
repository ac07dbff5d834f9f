"""Top-down pictures of a pick-and-place scene, of a plan drawn on it, and an animated GIF of the plan."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image

from llmtamp.domains.drawing import Canvas, write_gif
from llmtamp.domains.pick_place import robot
from llmtamp.domains.pick_place.model import BaseConf, BaseTraj, Block, Pose, Scene
from llmtamp.domains.pick_place.simulate import PlanState, PlanViolation, Simulator
from llmtamp.geometry.motion import interpolate_path

_WIDTH_PX = 1000
# a block whose type is a colour is drawn in it (the scene's own colour names what the reference drew)
_TYPE_FILLS = {"green": "seagreen", "red": "firebrick", "blue": "royalblue"}
_START, _PATH, _STOP, _FINAL = ("lightsteelblue", "navy"), "royalblue", "navy", "darkorange"


def block_fill(block: Block) -> str:
    return _TYPE_FILLS.get(block.type or "", block.color)


def _legend(canvas: Canvas, scene: Scene, plan: list[tuple[str, tuple]] | None) -> None:
    """Say what each mark is: the start, the goal region, the blocks by colour and, with a plan, its marks."""
    entries: list[tuple] = [("box", "robot base at the start (arrow: heading)", *_START)]
    if "plate" in scene.surfaces:
        entries.append(("box", "goal region: plate", scene.surfaces["plate"].color, "dimgray"))
    by_fill: dict[str, list[str]] = {}
    for name, block in scene.blocks.items():
        by_fill.setdefault(block_fill(block), []).append(name)
    entries += [("box", ", ".join(names), fill) for fill, names in by_fill.items()]
    if plan is not None:
        entries += [("line", "base path", _PATH), ("dot", "base stop (plan step)", _STOP),
                    ("box", "final pose of a placed block", None, _FINAL)]
    canvas.legend(entries)


def _bounds(scene: Scene, plan: list[tuple[str, tuple]] | None) -> tuple[float, float, float, float]:
    xmin, ymin, xmax, ymax = scene.view
    for _, args in plan or []:
        for a in args:
            if isinstance(a, BaseConf):
                xmin, ymin = min(xmin, a.x - 0.6), min(ymin, a.y - 0.6)
                xmax, ymax = max(xmax, a.x + 0.6), max(ymax, a.y + 0.6)
    return xmin, ymin, xmax, ymax


def _draw_world(canvas: Canvas, scene: Scene, poses: dict[str, Pose | None], base: BaseConf,
                held: tuple[str, object] | None = None, held_pose: Pose | None = None) -> None:
    order = np.argsort(scene.fixed.zs[:, 1], kind="stable")  # low bodies first, so tables sit under walls
    for i in order:
        name = scene.fixed.names[i]
        if "_leg" in name:
            continue
        canvas.box(scene.fixed[i], fill=scene.fixed_colors[i], outline="dimgray", label=None)
    for name, surf in scene.surfaces.items():
        canvas.text(surf.box.x, surf.box.y + surf.box.hy - 0.06, name, color="saddlebrown")
    for body, pose in poses.items():
        if pose is not None:
            block = scene.blocks[body]
            canvas.box(scene.block_box(body, pose), fill=block_fill(block), outline="black", label=body)
    canvas.box(robot.footprint_at(base)[0], fill=_START[0], outline=_START[1], alpha=0.45)
    canvas.heading(base.x, base.y, base.yaw, 0.3, "navy")
    if held is not None and held_pose is not None:
        block = scene.blocks[held[0]]
        canvas.box(scene.block_box(held[0], held_pose), fill=block_fill(block), outline="gold", width=3, label=held[0])


def _stack(images: list[Image.Image]) -> Image.Image:
    out = Image.new("RGB", (max(i.width for i in images), sum(i.height for i in images)), "white")
    y = 0
    for img in images:
        out.paste(img, (0, y))
        y += img.height
    return out


def _picture(scene: Scene, bounds: tuple[float, float, float, float], title: str,
             draw: Callable[[Canvas, bool], None]) -> Image.Image:
    """The main view, plus the scene's detail view under it; `draw(canvas)` paints one view."""
    canvas = Canvas(bounds, width_px=_WIDTH_PX, title=title)
    draw(canvas, True)
    images = [canvas.image()]
    if scene.zoom is not None:
        detail = Canvas(scene.zoom, width_px=_WIDTH_PX // 2, title="detail")
        draw(detail, False)
        images.append(detail.image())
    return _stack(images)


def render_scene(scene: Scene, path: str | Path, plan: list[tuple[str, tuple]] | None = None,
                 title: str | None = None) -> Path:
    """The initial scene; with a plan, its base paths, base confs and the target poses drawn on top."""
    state = Simulator(scene, goal=lambda state, checks: "").initial_state()

    def draw(canvas: Canvas, main: bool) -> None:
        _draw_world(canvas, scene, state.poses, state.base)
        if main:
            canvas.caption(scene.goal_text)
            if plan is not None:
                canvas.caption(f"{len(plan)} steps")
        for i, (name, args) in enumerate(plan or []):
            if name == "move_base" and isinstance(args[2], BaseTraj):
                canvas.polyline(args[2].path[:, :2], _PATH, width=2, arrow=True)
                canvas.point(args[1].x, args[1].y, _STOP, radius_px=3, label=str(i))
            elif name == "place" and isinstance(args[2], Pose):
                named = not main or scene.zoom is None  # where the picture is large enough to name it
                canvas.box(scene.block_box(args[1], args[2]), fill=None, outline=_FINAL, width=2,
                           label=args[1] if named else None)
        if main:
            _legend(canvas, scene, plan)

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _picture(scene, _bounds(scene, plan), title or scene.name, draw).save(path, format="PNG")
    return path


def render_plan_gif(scene: Scene, path: str | Path, plan: list[tuple[str, tuple]], frames_per_move: int = 6,
                    duration_ms: int = 350) -> Path:
    """One frame per pick/place and several along each base move; the held block rides above the base."""
    sim = Simulator(scene, goal=lambda state, checks: "")
    state: PlanState = sim.initial_state()
    bounds = _bounds(scene, plan)
    frames = []

    def frame(label: str, base: BaseConf) -> None:
        held_pose = None
        if state.held is not None:
            cx, cy, cz, cyaw = robot.carry_frame(base)
            held_pose = Pose(state.held[0], cx, cy, cz, cyaw)
        frames.append(_picture(scene, bounds, f"{scene.name}: {label}",
                               lambda canvas, main: _draw_world(canvas, scene, state.poses, base, state.held, held_pose)))

    frame("start", state.base)
    for i, (name, args) in enumerate(plan):
        if name == "move_base" and isinstance(args[2], BaseTraj):
            dense = interpolate_path(args[2].path, step=0.05, yaw_step=0.1)
            for j in np.linspace(0, len(dense) - 1, frames_per_move).astype(int)[1:-1]:
                frame(f"{i} move_base", BaseConf(*dense[j]))
        try:
            sim.apply(state, str(name).lower(), tuple(args))
        except PlanViolation as exc:  # draw up to the first invalid step
            frame(f"{i} {name}: INVALID ({exc})", state.base)
            break
        frame(f"{i} {name} {' '.join(str(a) for a in args[1:2])}", state.base)
    return write_gif(path, frames, duration_ms=duration_ms)
