"""Read the scene from a prompt's geometry text and propose values that satisfy what the text states.

Pick and place: surfaces (centre, size, top), fixed obstacles (oriented boxes with a z range), blocks (size,
initial pose) and the finger reach. A placement request names a block and a surface; the proposal is a slot
of a lattice laid over the surface (rows spaced so that neighbouring blocks leave the fingers room, plus the
rows between them), taken in farthest-first order; block i of the scene (in the order the text lists them)
gets slot i first, so blocks proposed separately do not overlap (4 corners and the centre for five blocks).

Rovers: floor bounds, obstacles (rocks are driven over), the rover disc, camera height, ranges and starts. A
sight request names a rover and a target (position, distance band); the proposal is a point on rings around
the target that keeps the disc clear of every obstacle by the stated margin, whose sight line passes no
obstacle taller than the camera, and that a grid search reaches from the rover's start.

Nothing here knows the domain's Python objects: a prompt that leaves a fact out leaves it out here too.
"""

from __future__ import annotations

import math
import random
import re
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

_NUM = r"([-+]?\d+(?:\.\d+)?)"
_SURFACE = re.compile(rf"^\s*(\S+): centre \({_NUM}, {_NUM}\), size {_NUM} x {_NUM}, top z={_NUM}", re.MULTILINE)
_BOX = re.compile(
    rf"^\s*(\S+): centre \({_NUM}, {_NUM}\), size {_NUM} x {_NUM}, yaw {_NUM}, z \[?{_NUM}(?:, |-){_NUM}\]?(.*)$"
)
_BLOCK = re.compile(rf"^\s*(\S+): {_NUM} x {_NUM} x {_NUM} \(.*\), at \({_NUM}, {_NUM}\), yaw {_NUM}", re.MULTILINE)
_FINGERS = re.compile(rf"fingers reach {_NUM} m")
_FLOOR = re.compile(rf"x and y in \[-?{_NUM}, {_NUM}\]")
_RADIUS = re.compile(rf"disc radius {_NUM} m")
_CAMERA = re.compile(rf"Camera: {_NUM} m above")
_RANGES = re.compile(rf"[Ii]maging range {_NUM} m, communication range {_NUM} m")
_START = re.compile(rf"^\s*(\S+) starts at \({_NUM}, {_NUM}", re.MULTILINE)
# the reference's prompts: axis-aligned boxes "name: ((x0, y0), (x1, y1))" (surfaces numbered), object extents
_AABB = re.compile(rf"^\s*(?:\d+: )?(\S+):? \(\({_NUM}, {_NUM}\), \({_NUM}, {_NUM}\)\)\s*$", re.MULTILINE)
_EXTENTS = re.compile(rf"Object (\S+) extents \(size_x, size_y\): \({_NUM}, {_NUM}\)")
_LIMITS = re.compile(rf"x in \[-?{_NUM}, {_NUM}\]")
DEFAULT_RADIUS = 0.2  # a rover's size when the prompt does not state it
LOW_OBSTACLES = "(simulator: obstacles of unknown height are low)"

GRID_STEP = 0.05  # metres per cell of the rover reachability search
CLEARANCE = 0.06  # extra room kept from obstacles (the rover body overhangs its disc when it turns)
SIGHT_CLEARANCE = 0.06  # the camera sees a box, not a point: keep that far from blockers along the sight line


@dataclass(frozen=True)
class Box:
    name: str
    x: float
    y: float
    hx: float
    hy: float
    yaw: float
    z0: float
    z1: float

    def distance(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Planar distance from points to this oriented rectangle (0 inside)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = px - self.x, py - self.y
        lx, ly = np.abs(c * dx + s * dy) - self.hx, np.abs(-s * dx + c * dy) - self.hy
        return np.hypot(np.maximum(lx, 0), np.maximum(ly, 0))

    def crossed_by(self, x0: float, y0: float, x1: float, y1: float, clearance: float = 0.0, steps: int = 80) -> bool:
        t = np.linspace(0.0, 1.0, steps)
        return bool((self.distance(x0 + t * (x1 - x0), y0 + t * (y1 - y0)) <= clearance).any())


@dataclass
class Scene:
    surfaces: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)  # centre x, y, half sizes
    obstacles: list[Box] = field(default_factory=list)
    blocks: dict[str, tuple[float, float, float, float, float]] = field(default_factory=dict)  # sx, sy, sz, x, y
    finger_reach: float = 0.0
    floor: float = 0.0
    radius: float = 0.0
    camera: float = 0.0
    ranges: tuple[float, float] = (0.0, 0.0)
    starts: dict[str, tuple[float, float]] = field(default_factory=dict)


@lru_cache(maxsize=64)
def read_scene(text: str) -> Scene:
    """Everything the geometry text states that the proposals use (missing items stay empty or 0)."""
    scene = Scene()
    m: re.Match[str] | None
    for m in _SURFACE.finditer(text):
        scene.surfaces[m.group(1)] = (float(m.group(2)), float(m.group(3)), float(m.group(4)) / 2, float(m.group(5)) / 2)
    in_rocks = False
    for line in text.splitlines():
        if not line.startswith(" "):
            in_rocks = line.lower().startswith("rocks")
        m = _BOX.match(line)
        if m and not in_rocks:
            x, y, sx, sy, yaw, z0, z1 = (float(v) for v in m.groups()[1:8])
            scene.obstacles.append(Box(m.group(1), x, y, sx / 2, sy / 2, yaw, z0, z1))
    for m in _BLOCK.finditer(text):
        sx, sy, sz, x, y = (float(v) for v in m.groups()[1:6])
        scene.blocks[m.group(1)] = (sx, sy, sz, x, y)
    for attr, regex in (("finger_reach", _FINGERS), ("radius", _RADIUS), ("camera", _CAMERA)):
        m = regex.search(text)
        if m:
            setattr(scene, attr, float(m.group(1)))
    m = _FLOOR.search(text)
    if m:
        scene.floor = float(m.group(2))
    m = _RANGES.search(text)
    if m:
        scene.ranges = (float(m.group(1)), float(m.group(2)))
    scene.starts = {m.group(1): (float(m.group(2)), float(m.group(3))) for m in _START.finditer(text)}
    _read_reference(text, scene)
    return scene


def _read_reference(text: str, scene: Scene) -> None:
    """What the reference's prompts state: numbered surface AABBs and an object's extents (placements), or the
    fixed obstacles' AABBs (rovers: heights unknown, so every obstacle is taken to block sight) and base limits."""
    surfaces_block = "Surfaces ((lower_x" in text
    m: re.Match[str] | None
    for m in _AABB.finditer(text):
        name, (x0, y0, x1, y1) = m.group(1).rstrip(":"), (float(v) for v in m.groups()[1:])
        box = ((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2)
        if surfaces_block and re.search(rf"^\s*\d+: {re.escape(name)} ", text, re.MULTILINE):
            scene.surfaces.setdefault(name, box)
        elif not any(b.name == name for b in scene.obstacles):
            height = 0.0 if LOW_OBSTACLES in text else math.inf
            scene.obstacles.append(Box(name, box[0], box[1], box[2], box[3], 0.0, 0.0, height))
    for m in _EXTENTS.finditer(text):
        scene.blocks.setdefault(m.group(1), (float(m.group(2)), float(m.group(3)), 0.0, math.nan, math.nan))
    if not scene.floor:
        m = _LIMITS.search(text)
        if m and "rover" in text:
            scene.floor = float(m.group(2))
    if scene.floor and not scene.radius:
        scene.radius = DEFAULT_RADIUS


# ---- pick and place ---------------------------------------------------------------------------------------
def _slots(scene: Scene, block: str, surface: str) -> list[tuple[float, float]]:
    """The block's candidate positions on the surface, farthest-first; the same for every request of a run."""
    area, extents = scene.surfaces[surface], scene.blocks[block][:2]
    return list(_slots_of(area, extents, scene.finger_reach, tuple(scene.obstacles)))


@lru_cache(maxsize=256)  # a run asks for the same few (block, surface) pairs every answer: O(n^2) each
def _slots_of(area: tuple[float, float, float, float], extents: tuple[float, float], finger_reach: float,
              obstacles: tuple[Box, ...]) -> tuple[tuple[float, float], ...]:
    cx, cy, hx, hy = area
    sx, sy = extents
    half = max(sx, sy) / 2
    spacing = max(2 * half, finger_reach + half) + 0.015
    margin = 0.005
    axes = []
    for c, h in ((cx, hx), (cy, hy)):
        lo, hi = c - h + half + margin, c + h - half - margin
        if hi < lo:
            return ()
        n = 2 * int((hi - lo) // spacing) + 1  # the spaced rows plus the rows between them (a quincunx)
        axes.append([c] if n == 1 else list(np.linspace(lo, hi, n)))
    free = []
    for x in axes[0]:
        for y in axes[1]:
            if all(float(b.distance(np.array(x), np.array(y))) > half + 0.01 for b in obstacles):
                free.append((float(x), float(y)))
    return tuple(_spread(free))


def _spread(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points in farthest-first order from the first, so the first k slots are as far apart as they can be.

    Each point keeps its distance to the nearest chosen one, updated once per choice (n^2 distances, not n^3);
    ties go to the earliest point, as a scan of the remaining points in their order would give."""
    if not points:
        return points
    order = [points[0]]
    rest = list(points[1:])
    nearest = [math.hypot(p[0] - points[0][0], p[1] - points[0][1]) for p in rest]
    while rest:
        i = max(range(len(rest)), key=nearest.__getitem__)
        best = rest.pop(i)
        nearest.pop(i)
        order.append(best)
        nearest = [min(d, math.hypot(p[0] - best[0], p[1] - best[1])) for d, p in zip(nearest, rest)]
    return order


def placements(scene: Scene, block: str, surface: str, count: int, attempt: int, rng: random.Random,
               p_collide: float) -> list[tuple]:
    """`count` (x, y, yaw) placements of `block` on `surface`; each collides with probability `p_collide`."""
    slots = _slots(scene, block, surface)
    if not slots:
        return []
    others = [b for b in scene.blocks if b != block]
    index = list(scene.blocks).index(block)
    # slots in initial use by other blocks go last; this block's own slot first, rotated on repeated requests
    occupied = {
        i for i, (x, y) in enumerate(slots)
        for b in others if math.hypot(x - scene.blocks[b][3], y - scene.blocks[b][4]) < max(scene.blocks[b][:2]) + 0.02
    }
    cx, cy, hx, hy = scene.surfaces[surface]
    half = max(scene.blocks[block][:2]) / 2
    room_x, room_y = max(0.0, hx - half - 0.005), max(0.0, hy - half - 0.005)
    order = [(index + attempt + k) % len(slots) for k in range(len(slots))]
    order = [i for i in order if i not in occupied] + [i for i in order if i in occupied]
    out = []
    for k in range(count):
        x, y = slots[order[k % len(order)]]
        jitter = 0.004 * (k // len(order) + 1)
        x, y = x + rng.uniform(-jitter, jitter), y + rng.uniform(-jitter, jitter)
        x, y = min(max(x, cx - room_x), cx + room_x), min(max(y, cy - room_y), cy + room_y)  # stay on the surface
        if rng.random() < p_collide:
            x, y = _collision(scene, block, surface, slots, index, rng)
        out.append((x, y, 0.0))
    return out


def _collision(scene: Scene, block: str, surface: str, slots: list, index: int,
               rng: random.Random) -> tuple[float, float]:
    """A placement that overlaps another block's slot (fails later) or hangs over the edge (fails locally)."""
    others = [i for i in range(len(slots)) if i != index % len(slots)]
    if others and rng.random() < 0.5:
        return slots[rng.choice(others)]
    cx, cy, hx, hy = scene.surfaces[surface]
    return cx + hx, cy + rng.uniform(-hy, hy)


# ---- rovers -------------------------------------------------------------------------------------------------
def _clearance(scene: Scene, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    d = np.full(np.shape(px), np.inf)
    for b in scene.obstacles:
        d = np.minimum(d, b.distance(px, py))
    return d


@lru_cache(maxsize=32)
def _reachable(text: str, start: tuple[float, float], margin: float) -> tuple[np.ndarray, float]:
    """Boolean grid of the cells a rover disc reaches from `start` (4-connected search), and its origin."""
    scene = read_scene(text)
    limit = scene.floor
    coords = np.arange(-limit, limit + 1e-9, GRID_STEP)
    gx, gy = np.meshgrid(coords, coords, indexing="ij")
    free = (_clearance(scene, gx, gy) > scene.radius + margin) & (np.abs(gx) < limit - scene.radius) & (np.abs(gy) < limit - scene.radius)
    seen = np.zeros_like(free)
    i, j = int(round((start[0] + limit) / GRID_STEP)), int(round((start[1] + limit) / GRID_STEP))
    if not (0 <= i < free.shape[0] and 0 <= j < free.shape[1]):
        return seen, limit
    stack = [(i, j)]
    seen[i, j] = True
    while stack:
        a, b = stack.pop()
        for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            na, nb = a + da, b + db
            if 0 <= na < free.shape[0] and 0 <= nb < free.shape[1] and free[na, nb] and not seen[na, nb]:
                seen[na, nb] = True
                stack.append((na, nb))
    return seen, limit


def sight_positions(text: str, rover: str, target: tuple[float, float], band: tuple[float, float], margin: float,
                    count: int, attempt: int, rng: random.Random, p_collide: float) -> list[tuple]:
    """`count` (x, y, theta) rover positions seeing `target` from a distance in `band`, reachable from the start."""
    scene = read_scene(text)
    start = scene.starts.get(rover)
    if not scene.floor:
        return []
    if start is not None:
        seen, limit = _reachable(text, start, margin)
    else:  # the prompt does not say where the rover is: any free cell may be reachable
        limit = scene.floor
        n = int(round(2 * limit / GRID_STEP)) + 1
        seen = np.ones((n, n), dtype=bool)
    tx, ty = target
    radius = scene.radius + margin + CLEARANCE
    tall = [b for b in scene.obstacles if b.z1 > scene.camera and b.distance(np.array(tx), np.array(ty)) > 0.05]
    others = [xy for v, xy in scene.starts.items() if v != rover]
    lo, hi = band
    found = []
    for d in np.linspace(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), 5):
        for a in np.linspace(-math.pi, math.pi, 36, endpoint=False):
            x, y = tx + d * math.cos(a), ty + d * math.sin(a)
            i, j = int(round((x + limit) / GRID_STEP)), int(round((y + limit) / GRID_STEP))
            if not (0 <= i < seen.shape[0] and 0 <= j < seen.shape[1] and seen[i, j]):
                continue
            if float(_clearance(scene, np.array(x), np.array(y))) <= radius:
                continue
            if any(math.hypot(x - ox, y - oy) < 2 * scene.radius + 0.05 for ox, oy in others):
                continue
            if any(b.crossed_by(x, y, tx, ty, SIGHT_CLEARANCE) for b in tall):
                continue
            if any(_segment_point_distance((x, y), (tx, ty), o) < scene.radius + 0.02 for o in others):
                continue
            found.append((math.hypot(x - start[0], y - start[1]) if start else abs(d - (lo + hi) / 2), x, y))
    if not found and any(math.isinf(b.z1) for b in tall):
        # the prompt gave no heights (the reference's AABBs): taking every obstacle as a sight blocker left
        # nothing, so guess, as a model would, that the sight line passes over them
        return sight_positions(_without_heights(text), rover, target, band, margin, count, attempt, rng, p_collide)
    found.sort()
    out = []
    stride = max(1, len(found) // (count + 1))
    picks: list[int] = []
    for k in range(min(count, len(found))):  # spread over the candidates, each at most once
        i = (attempt * count + k * stride) % len(found)
        while i in picks:
            i = (i + 1) % len(found)
        picks.append(i)
    for i in picks:
        _, x, y = found[i]
        if rng.random() < p_collide and scene.obstacles:
            b = min(scene.obstacles, key=lambda o: float(o.distance(np.array(x), np.array(y))))
            x, y = b.x, b.y  # inside the nearest obstacle
        out.append((x, y, math.atan2(ty - y, tx - x)))
    return out


def _without_heights(text: str) -> str:
    """The prompt text with a note that makes `read_scene` treat obstacles of unknown height as low."""
    return text + "\n" + LOW_OBSTACLES


def _segment_point_distance(a: tuple[float, float], b: tuple[float, float], p: tuple[float, float]) -> float:
    ax, ay = a
    bx, by = b
    px, py = p
    dx, dy = bx - ax, by - ay
    t = max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy or 1.0)))
    return math.hypot(ax + t * dx - px, ay + t * dy - py)


def box_centre(scene: Scene, name: str) -> tuple[float, float] | None:
    for b in scene.obstacles:
        if b.name == name:
            return b.x, b.y
    return None
