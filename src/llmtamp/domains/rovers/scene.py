"""The Rovers scene (DOMAINS.md, Rovers): fixed structure, seeded random content, and the rover's body.

Everything is a 2.5D box except the rover's base disc. Fixed bodies (walls, divider, lander, mounds, posts,
objectives) are obstacles for the rovers; rocks are not (rovers drive over them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from llmtamp.errors import ConfigError
from llmtamp.geometry.shapes import Box, BoxSet, Disc, disc_obb_overlap, obb_overlap, rotated_half_extent, z_overlap

# Floor and structure (metres).
LIMIT = 2.5
WALL_HEIGHT = 0.1
WALL_THICKNESS = 0.1
MOUND_SIZE, MOUND_HEIGHT = 0.5, 0.1
MOUND_CENTRES = ((2.0, 2.0), (-2.0, 2.0), (0.5, 2.0), (-0.5, 2.0))
LANDER_XY, LANDER_SIZE, LANDER_HEIGHT = (-1.9, -2.0), (1.009, 0.691), 0.41
POST_SIZE, POST_HEIGHT, POST_COUNT, POST_CLEARANCE = 0.1, 0.4, 8, 0.01
OBJECTIVE_SIZE, OBJECTIVE_HEIGHT = 0.07, 0.2
ROCK_KINDS = (("stone", 0.075, 0.01), ("soil", 0.1, 0.005))  # (type, side, height)
ROCKS_PER_KIND, ROCK_CLEARANCE = 3, 0.2

# Rover body: base disc plus a plate stack; the camera looks forward, horizontally.
ROVER_RADIUS, ROVER_DISC_Z = 0.176, (0.005, 0.114)
ROVER_PLATE_HALF, ROVER_PLATE_OFFSET, ROVER_PLATE_Z = (0.145, 0.17), -0.014, (0.114, 0.40)
ROVER_OCCLUDER_HALF, ROVER_OCCLUDER_Z = (0.176, 0.176), (0.005, 0.40)  # what another rover's sight line hits
ROVER_SPIN_RADIUS = math.hypot(ROVER_PLATE_HALF[0] - ROVER_PLATE_OFFSET, ROVER_PLATE_HALF[1])
CAMERA_OFFSET, CAMERA_HEIGHT = (-0.087, -0.0125), 0.30
CAMERA_HFOV, CAMERA_VFOV, CAMERA_DEPTH = 0.785, 0.602, 2.0
COM_RANGE, COM_RAY_RADIUS = 4.0, 0.01
ROVER_STARTS = {"v0": (1.0, -1.75, math.pi), "v1": (-1.0, -1.75, 0.0)}

PLAN_MARGIN = 0.02  # clearance kept by the samplers and the motion planner; the ground truth uses none


@dataclass
class RoverScene:
    """One generated layout. `fixed` holds every obstacle, named; rocks are separate (not obstacles)."""

    k: int
    seed: int
    fixed: BoxSet
    mounds: dict[str, Box]
    objectives: dict[str, Box]
    objective_mound: dict[str, str]
    lander: Box
    posts: dict[str, Box]
    rocks: dict[str, Box]
    rock_type: dict[str, str]
    starts: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def rovers(self) -> list[str]:
        return sorted(self.starts)

    def obstacles_except(self, *names: str) -> BoxSet:
        """The fixed bodies without the named ones (a sight line's own target and its support)."""
        keep = np.array([n not in names for n in self.fixed.names], dtype=bool)
        return self.fixed.subset(keep)

    def target_box(self, name: str) -> Box:
        return self.lander if name == "lander" else self.objectives[name]


def _structure() -> tuple[list[Box], list[str]]:
    half = LIMIT
    t = WALL_THICKNESS
    boxes = [
        Box.from_size(0.0, half, 2 * half + t, t, 0.0, WALL_HEIGHT),
        Box.from_size(0.0, -half, 2 * half + t, t, 0.0, WALL_HEIGHT),
        Box.from_size(half, 0.0, t, 2 * half + t, 0.0, WALL_HEIGHT),
        Box.from_size(-half, 0.0, t, 2 * half + t, 0.0, WALL_HEIGHT),
        Box.from_size(0.0, 0.0, 0.1, 2 * half, 0.0, 0.1),
        Box.from_size(*LANDER_XY, *LANDER_SIZE, 0.0, LANDER_HEIGHT),
    ]
    return boxes, ["wall_north", "wall_south", "wall_east", "wall_west", "divider", "lander"]


def _start_discs(radius: float) -> list[Disc]:
    return [Disc(x, y, radius, 0.0, 1.0) for x, y, _ in ROVER_STARTS.values()]


def generate(k: int, seed: int, rng: np.random.Generator) -> RoverScene:
    """Build the layout for `k` objectives from `rng` (which the streams go on using afterwards)."""
    if not 1 <= k <= len(MOUND_CENTRES):
        raise ConfigError(f"rovers needs 1 <= k <= {len(MOUND_CENTRES)} objectives (one per mound), got k={k}")
    boxes, names = _structure()
    lander = boxes[-1]
    order = rng.permutation(len(MOUND_CENTRES))
    mounds = {}
    for i, m in enumerate(order):
        mounds[f"mound{i}"] = Box.from_size(*MOUND_CENTRES[m], MOUND_SIZE, MOUND_SIZE, 0.0, MOUND_HEIGHT)
    boxes += list(mounds.values())
    names += list(mounds)

    inner = LIMIT - WALL_THICKNESS / 2
    posts: dict[str, Box] = {}
    spin = _start_discs(ROVER_SPIN_RADIUS)
    while len(posts) < POST_COUNT:
        x, y = rng.uniform(-inner, inner, size=2)
        post = Box.from_size(x, y, POST_SIZE, POST_SIZE, 0.0, POST_HEIGHT)
        placed = BoxSet.from_boxes(boxes)
        far_from_starts = all(not _planar_disc_hit(post, d, POST_CLEARANCE) for d in spin)
        if far_from_starts and not placed.any_hit(post, POST_CLEARANCE):
            posts[f"post{len(posts)}"] = post
            boxes.append(post)
            names.append(f"post{len(posts) - 1}")

    objectives, objective_mound = {}, {}
    for i in range(k):
        mound = mounds[f"mound{i}"]
        yaw = float(rng.uniform(-math.pi, math.pi))
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        ext = OBJECTIVE_SIZE / 2 * (c + s)
        x, y = rng.uniform(-(mound.hx - ext), mound.hx - ext, size=2) + (mound.x, mound.y)
        z0 = mound.z1
        objectives[f"o{i}"] = Box(float(x), float(y), yaw, OBJECTIVE_SIZE / 2, OBJECTIVE_SIZE / 2, z0, z0 + OBJECTIVE_HEIGHT)
        objective_mound[f"o{i}"] = f"mound{i}"
    boxes += list(objectives.values())
    names += list(objectives)
    fixed = BoxSet.from_boxes(boxes, names)

    rocks, rock_type = {}, {}
    rover_discs = _start_discs(ROVER_RADIUS)
    # Clearance is planar: rocks sit on the floor and every obstacle reaches above them.
    taken = [_column(b) for b in fixed]
    for kind, side, height in ROCK_KINDS:
        for j in range(ROCKS_PER_KIND):
            while True:
                x, y = rng.uniform(-inner, inner, size=2)
                rock = Box.from_size(x, y, side, side, 0.0, height, yaw=float(rng.uniform(-math.pi, math.pi)))
                column = _column(rock)
                if BoxSet.from_boxes(taken).any_hit(column, ROCK_CLEARANCE):
                    continue
                if any(_planar_disc_hit(column, d, ROCK_CLEARANCE) for d in rover_discs):
                    continue
                rocks[f"{kind}{j}"] = rock
                rock_type[f"{kind}{j}"] = kind
                taken.append(column)
                break
    starts = {v: np.array(q, dtype=float) for v, q in ROVER_STARTS.items()}
    return RoverScene(k, seed, fixed, mounds, objectives, objective_mound, lander, posts, rocks, rock_type, starts)


def _column(box: Box) -> Box:
    """The box's footprint as a tall column, for planar clearance tests."""
    return Box(box.x, box.y, box.yaw, box.hx, box.hy, 0.0, 1.0)


def _planar_disc_hit(box: Box, disc: Disc, margin: float) -> bool:
    """Planar test of a box against a disc, ignoring heights."""
    return bool(disc_obb_overlap((disc.x, disc.y), disc.r, (box.x, box.y), (box.hx, box.hy), box.yaw, margin))


class RoverBody:
    """Vectorized collision of rover configurations (N, 3) against a fixed box set.

    A broad phase (the rover's bounding square against each box's bounding rectangle) keeps the exact disc and
    plate tests to the few nearby (configuration, box) pairs.
    """

    def __init__(self, obstacles: BoxSet, margin: float = 0.0):
        self.obstacles, self.margin = obstacles, margin
        self._disc_z = z_overlap(obstacles.zs[:, 0], obstacles.zs[:, 1], *ROVER_DISC_Z, margin)
        self._plate_z = z_overlap(obstacles.zs[:, 0], obstacles.zs[:, 1], *ROVER_PLATE_Z, margin)
        ex, ey = rotated_half_extent(obstacles.halves[:, 0], obstacles.halves[:, 1], obstacles.yaws)
        reach = ROVER_SPIN_RADIUS + margin + 1e-9
        self._lo = obstacles.centers - np.column_stack([ex, ey]) - reach
        self._hi = obstacles.centers + np.column_stack([ex, ey]) + reach

    def _pair_hits(self, confs: np.ndarray, ci: np.ndarray, bi: np.ndarray) -> np.ndarray:
        """Exact test of the listed (configuration, box) pairs."""
        b = self.obstacles
        xy, theta = confs[ci, :2], confs[ci, 2]
        hit = self._disc_z[bi] & disc_obb_overlap(xy, ROVER_RADIUS, b.centers[bi], b.halves[bi], b.yaws[bi], self.margin)
        plate = ~hit & self._plate_z[bi]
        if np.any(plate):
            pi = np.flatnonzero(plate)
            centre = xy[pi] + ROVER_PLATE_OFFSET * np.column_stack([np.cos(theta[pi]), np.sin(theta[pi])])
            j = bi[pi]
            half = np.array(ROVER_PLATE_HALF)
            hit[pi] = obb_overlap(centre, half, theta[pi], b.centers[j], b.halves[j], b.yaws[j], self.margin)
        return hit

    def _candidates(self, confs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = confs[:, 0:1], confs[:, 1:2]
        near = (x > self._lo[:, 0]) & (x < self._hi[:, 0]) & (y > self._lo[:, 1]) & (y < self._hi[:, 1])
        ci, bi = np.nonzero(near)
        return ci, bi

    def collides(self, confs: np.ndarray) -> np.ndarray:
        """bool (N,): the rover at each configuration hits an obstacle or leaves the floor limits."""
        confs = np.atleast_2d(np.asarray(confs, dtype=float))
        out = np.any(np.abs(confs[:, :2]) > LIMIT, axis=1)
        ci, bi = self._candidates(confs)
        if len(ci):
            hit = self._pair_hits(confs, ci, bi)
            out[ci[hit]] = True
        return out

    def spin_free(self, xy: np.ndarray) -> np.ndarray:
        """bool (N,): the rover can turn on the spot at each point (disc of the plate's sweep is clear)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        out = np.all(np.abs(xy) <= LIMIT, axis=1)
        ci, bi = self._candidates(np.column_stack([xy, np.zeros(len(xy))]))
        if len(ci):
            b = self.obstacles
            p = xy[ci]
            low = self._disc_z[bi] & disc_obb_overlap(p, ROVER_RADIUS, b.centers[bi], b.halves[bi], b.yaws[bi], self.margin)
            tall = self._plate_z[bi] & disc_obb_overlap(p, ROVER_SPIN_RADIUS, b.centers[bi], b.halves[bi], b.yaws[bi], self.margin)
            out[ci[low | tall]] = False
        return out

    def hit_names(self, q: np.ndarray) -> list[str]:
        """Names of the obstacles the rover at q touches (for failure messages)."""
        confs = np.asarray(q, dtype=float)[None]
        ci, bi = self._candidates(confs)
        hit = self._pair_hits(confs, ci, bi) if len(ci) else np.zeros(0, dtype=bool)
        return [self.obstacles.names[b] for b in bi[hit]]


def occluder(q: np.ndarray) -> BoxSet:
    """The rover at q as the one box another rover's sight line may hit."""
    return BoxSet(np.asarray(q[:2], dtype=float)[None], np.array([ROVER_OCCLUDER_HALF]), [q[2]], [ROVER_OCCLUDER_Z])


def camera_pose(q: np.ndarray) -> tuple[np.ndarray, float]:
    """Camera position (x, y, z) and heading for base configuration q."""
    c, s = math.cos(q[2]), math.sin(q[2])
    ox, oy = CAMERA_OFFSET
    return np.array([q[0] + c * ox - s * oy, q[1] + s * ox + c * oy, CAMERA_HEIGHT]), float(q[2])
