"""2.5D shapes and vectorized overlap tests.

A 2.5D shape is a convex planar region with a height interval ``[z0, z1]``; two shapes collide when their planar
regions overlap AND their z-intervals overlap. Overlap is *strict* (shapes that only touch do not collide), so a
block resting on a table top does not collide with the table. Every test takes a ``margin`` (metres): the shapes
collide when they come closer than ``margin`` (planar and vertical), which makes a test conservative.

Scalar shapes (immutable, cheap to build):

- ``Box(x, y, yaw, hx, hy, z0, z1)``: oriented rectangle, centre (x, y), half extents (hx, hy) along its own axes.
  ``Box.from_size(x, y, sx, sy, z0, z1, yaw=0.0)`` takes full sizes. ``corners()`` -> (4, 2); ``aabb()``.
- ``Disc(x, y, r, z0, z1)``.
- ``Polygon(vertices, z0, z1)``: convex polygon, vertices (N, 2) in either winding.

Batches (one array per field, N shapes):

- ``BoxSet(centers (N,2), halves (N,2), yaws (N,), zs (N,2), names=None)``; ``BoxSet.from_boxes([...])``,
  ``len()``, ``[i] -> Box``, ``subset(mask_or_indices)``, ``concat(a, b)``, ``transformed(x, y, yaw)``.
- ``set.hits(shape, margin=0.0) -> bool (N,)``: which boxes of the set collide with ``shape`` (Box, Disc,
  Polygon); ``set.any_hit(shape)`` -> bool.
- ``set.pairwise(other, margin=0.0) -> bool (N, M)``: every box of ``set`` against every box of ``other``;
  ``set.any_pairwise(other)`` -> bool (bounding-box pre-filtered); ``bounds()``, ``near(bounds)``.

Array kernels (broadcasting over leading dimensions, for callers that keep their own arrays):

- ``obb_overlap(c1, h1, yaw1, c2, h2, yaw2, margin=0.0)``: planar separating-axis test of oriented boxes.
- ``disc_obb_overlap(c, r, cb, hb, yawb, margin=0.0)``; ``disc_disc_overlap(c1, r1, c2, r2, margin=0.0)``.
- ``polygon_obb_overlap(vertices (K,2), cb (...,2), hb, yawb, margin=0.0)``: one convex polygon vs boxes.
- ``z_overlap(z0a, z1a, z0b, z1b, margin=0.0)``.
- ``collide(a, b, margin=0.0) -> bool``: any two scalar shapes; ``box_box_overlap(a, b, margin)``: planar only,
  plain floats (fast for single pairs).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

BoolArray = NDArray[np.bool_]


# ----------------------------------------------------------------------------------------------- scalar shapes


@dataclass(frozen=True)
class Box:
    """Oriented rectangle with a height interval; (hx, hy) are half extents along the box's own axes."""

    x: float
    y: float
    yaw: float
    hx: float
    hy: float
    z0: float
    z1: float

    @classmethod
    def from_size(cls, x: float, y: float, sx: float, sy: float, z0: float, z1: float, yaw: float = 0.0) -> "Box":
        return cls(float(x), float(y), float(yaw), sx / 2.0, sy / 2.0, float(z0), float(z1))

    def corners(self) -> np.ndarray:
        """Planar corners (4, 2), counter-clockwise."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.array([[-self.hx, -self.hy], [self.hx, -self.hy], [self.hx, self.hy], [-self.hx, self.hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.x, self.y])

    def aabb(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the planar footprint."""
        ex, ey = rotated_half_extent(self.hx, self.hy, self.yaw)
        return (self.x - ex, self.y - ey, self.x + ex, self.y + ey)

    def moved(self, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> "Box":
        return Box(self.x + dx, self.y + dy, self.yaw, self.hx, self.hy, self.z0 + dz, self.z1 + dz)

    def __repr__(self) -> str:
        return (
            f"Box(x={self.x:.3f}, y={self.y:.3f}, yaw={self.yaw:.2f}, size={2 * self.hx:.3f}x{2 * self.hy:.3f}, "
            f"z=[{self.z0:.3f},{self.z1:.3f}])"
        )


@dataclass(frozen=True)
class Disc:
    """Planar disc with a height interval (a vertical cylinder)."""

    x: float
    y: float
    r: float
    z0: float
    z1: float


@dataclass(frozen=True, eq=False)
class Polygon:
    """Convex planar polygon with a height interval."""

    vertices: np.ndarray
    z0: float
    z1: float

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise ValueError(f"a polygon needs (N>=3, 2) vertices, got shape {v.shape}")
        object.__setattr__(self, "vertices", v)


Shape = Box | Disc | Polygon


@overload
def rotated_half_extent(hx: float, hy: float, yaw: float) -> tuple[float, float]: ...


@overload
def rotated_half_extent(hx: NDArray | float, hy: NDArray | float, yaw: NDArray) -> tuple[NDArray, NDArray]: ...


@overload
def rotated_half_extent(hx: NDArray, hy: NDArray | float, yaw: NDArray | float) -> tuple[NDArray, NDArray]: ...


def rotated_half_extent(
    hx: NDArray | float, hy: NDArray | float, yaw: NDArray | float
) -> tuple[NDArray | float, NDArray | float]:
    """Half extents of the axis-aligned bounding box of a rotated rectangle."""
    c, s = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
    return hx * c + hy * s, hx * s + hy * c


# ----------------------------------------------------------------------------------------------- array kernels


def z_overlap(z0a: ArrayLike, z1a: ArrayLike, z0b: ArrayLike, z1b: ArrayLike, margin: float = 0.0) -> BoolArray:
    """Strict overlap of height intervals (closer than `margin` counts)."""
    return (np.asarray(z0a) < np.asarray(z1b) + margin) & (np.asarray(z0b) < np.asarray(z1a) + margin)


def _axes(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c, s], axis=-1), np.stack([-s, c], axis=-1)


def obb_overlap(
    c1: ArrayLike,
    h1: ArrayLike,
    yaw1: ArrayLike,
    c2: ArrayLike,
    h2: ArrayLike,
    yaw2: ArrayLike,
    margin: float = 0.0,
) -> BoolArray:
    """Separating-axis test of oriented rectangles; c and h are (..., 2), yaw (...); broadcasts.

    Written per component with the relative angle, so it costs a few dozen elementwise operations.
    """
    c1, h1, c2, h2 = (np.asarray(a, dtype=float) for a in (c1, h1, c2, h2))
    yaw1, yaw2 = np.asarray(yaw1, dtype=float), np.asarray(yaw2, dtype=float)
    dx, dy = c2[..., 0] - c1[..., 0], c2[..., 1] - c1[..., 1]
    a1x, a1y, a2x, a2y = h1[..., 0], h1[..., 1], h2[..., 0], h2[..., 1]
    co1, si1, co2, si2 = np.cos(yaw1), np.sin(yaw1), np.cos(yaw2), np.sin(yaw2)
    rel = yaw2 - yaw1
    cd, sd = np.abs(np.cos(rel)), np.abs(np.sin(rel))
    ok = np.abs(dx * co1 + dy * si1) < a1x + a2x * cd + a2y * sd + margin
    ok &= np.abs(-dx * si1 + dy * co1) < a1y + a2x * sd + a2y * cd + margin
    ok &= np.abs(dx * co2 + dy * si2) < a2x + a1x * cd + a1y * sd + margin
    ok &= np.abs(-dx * si2 + dy * co2) < a2y + a1x * sd + a1y * cd + margin
    return ok


def disc_obb_overlap(
    c: ArrayLike, r: ArrayLike, cb: ArrayLike, hb: ArrayLike, yawb: ArrayLike, margin: float = 0.0
) -> BoolArray:
    """Disc vs oriented rectangle: distance from the centre to the rectangle below r (+ margin)."""
    c, cb, hb = (np.asarray(a, dtype=float) for a in (c, cb, hb))
    u, v = _axes(np.asarray(yawb, dtype=float))
    d = c - cb
    lx, ly = np.sum(d * u, -1), np.sum(d * v, -1)
    qx = np.abs(lx) - hb[..., 0]
    qy = np.abs(ly) - hb[..., 1]
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
    inside = np.minimum(np.maximum(qx, qy), 0.0)
    return outside + inside < np.asarray(r, dtype=float) + margin


def disc_disc_overlap(c1: ArrayLike, r1: ArrayLike, c2: ArrayLike, r2: ArrayLike, margin: float = 0.0) -> BoolArray:
    d = np.asarray(c1, dtype=float) - np.asarray(c2, dtype=float)
    return np.hypot(d[..., 0], d[..., 1]) < np.asarray(r1) + np.asarray(r2) + margin


def polygon_obb_overlap(
    vertices: ArrayLike, cb: ArrayLike, hb: ArrayLike, yawb: ArrayLike, margin: float = 0.0
) -> BoolArray:
    """One convex polygon (K, 2) against oriented rectangles (..., 2): separating-axis test on all edge normals."""
    vertices = np.asarray(vertices, dtype=float)
    cb, hb = np.asarray(cb, dtype=float), np.asarray(hb, dtype=float)
    u, v = _axes(np.asarray(yawb, dtype=float))
    edges = np.roll(vertices, -1, axis=0) - vertices
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=-1)
    lengths = np.linalg.norm(normals, axis=-1)
    normals = normals[lengths > 1e-12] / lengths[lengths > 1e-12, None]
    result = np.ones(np.broadcast_shapes(cb.shape[:-1], hb.shape[:-1], np.shape(yawb)), dtype=bool)
    # Polygon normals: project the polygon (fixed) and each box (centre +- radius).
    proj = vertices @ normals.T  # (K, A)
    pmin, pmax = proj.min(axis=0), proj.max(axis=0)
    for a, n in enumerate(normals):
        centre = cb @ n
        rad = hb[..., 0] * np.abs(u @ n) + hb[..., 1] * np.abs(v @ n)
        result &= (centre - rad < pmax[a] + margin) & (centre + rad > pmin[a] - margin)
    # Box axes: project the polygon on each box's axes.
    for axis, h in ((u, hb[..., 0]), (v, hb[..., 1])):
        pv = np.einsum("kd,...d->...k", vertices, axis)  # (..., K)
        centre = np.sum(cb * axis, -1)
        result &= (pv.min(axis=-1) < centre + h + margin) & (pv.max(axis=-1) > centre - h - margin)
    return result


def _polygon_disc_overlap(vertices: NDArray, c: ArrayLike, r: float, margin: float) -> bool:
    """Distance from a disc centre to a convex polygon below r (+ margin)."""
    p = np.asarray(c, dtype=float)
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-24), 0.0, 1.0)
    dist = np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=-1))
    cross = ab[:, 0] * (p[1] - a[:, 1]) - ab[:, 1] * (p[0] - a[:, 0])
    inside = bool(np.all(cross >= 0) or np.all(cross <= 0))
    return inside or dist < r + margin


def _polygon_polygon_overlap(va: np.ndarray, vb: np.ndarray, margin: float) -> bool:
    for poly in (va, vb):
        edges = np.roll(poly, -1, axis=0) - poly
        for n in np.stack([-edges[:, 1], edges[:, 0]], axis=-1):
            norm = np.linalg.norm(n)
            if norm < 1e-12:
                continue
            n = n / norm
            pa, pb = va @ n, vb @ n
            if pa.max() + margin <= pb.min() or pb.max() + margin <= pa.min():
                return False
    return True


def box_box_overlap(a: Box, b: Box, margin: float = 0.0) -> bool:
    """Planar separating-axis test of two scalar boxes in plain floats (no numpy overhead on hot paths)."""
    dx, dy = b.x - a.x, b.y - a.y
    reach = math.hypot(a.hx, a.hy) + math.hypot(b.hx, b.hy) + margin
    if dx * dx + dy * dy >= reach * reach:
        return False
    ca, sa, cb, sb = math.cos(a.yaw), math.sin(a.yaw), math.cos(b.yaw), math.sin(b.yaw)
    for ax, ay in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = a.hx * abs(ca * ax + sa * ay) + a.hy * abs(-sa * ax + ca * ay)
        rb = b.hx * abs(cb * ax + sb * ay) + b.hy * abs(-sb * ax + cb * ay)
        if abs(dx * ax + dy * ay) >= ra + rb + margin:
            return False
    return True


def collide(a: Shape, b: Shape, margin: float = 0.0) -> bool:
    """Whether two scalar shapes collide (planar overlap and z-interval overlap)."""
    if not (a.z0 < b.z1 + margin and b.z0 < a.z1 + margin):
        return False
    if isinstance(a, Box) and isinstance(b, Box):
        return box_box_overlap(a, b, margin)
    if isinstance(a, Disc) and isinstance(b, Disc):
        return bool(disc_disc_overlap((a.x, a.y), a.r, (b.x, b.y), b.r, margin))
    if isinstance(b, Disc):  # a is not a Disc here: put the disc first
        a, b = b, a
    if isinstance(a, Disc):
        if isinstance(b, Box):
            return bool(disc_obb_overlap((a.x, a.y), a.r, (b.x, b.y), (b.hx, b.hy), b.yaw, margin))
        if isinstance(b, Polygon):
            return _polygon_disc_overlap(b.vertices, (a.x, a.y), a.r, margin)
    if isinstance(a, Polygon) and isinstance(b, Box):
        a, b = b, a
    if isinstance(b, Polygon) and isinstance(a, Box):
        return bool(polygon_obb_overlap(b.vertices, (a.x, a.y), (a.hx, a.hy), a.yaw, margin))
    if isinstance(a, Polygon) and isinstance(b, Polygon):
        return _polygon_polygon_overlap(a.vertices, b.vertices, margin)
    raise TypeError(f"not two shapes: {type(a).__name__}, {type(b).__name__}")


# ----------------------------------------------------------------------------------------------- batches


class BoxSet:
    """N oriented boxes as arrays, for one-against-many and many-against-many tests."""

    __slots__ = ("centers", "halves", "yaws", "zs", "names", "_bounds", "_rows")

    def __init__(
        self,
        centers: ArrayLike,
        halves: ArrayLike,
        yaws: ArrayLike,
        zs: ArrayLike,
        names: Sequence[str] | None = None,
    ):
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        n = len(self.centers)
        self.halves = np.asarray(halves, dtype=float).reshape(n, 2)
        self.yaws = np.asarray(yaws, dtype=float).reshape(n)
        self.zs = np.asarray(zs, dtype=float).reshape(n, 2)
        self.names = list(names) if names is not None else [""] * n
        self._bounds: np.ndarray | None = None  # caches: a BoxSet is treated as immutable
        self._rows: list[Box] | None = None
        if len(self.names) != n:
            raise ValueError(f"{len(self.names)} names for {n} boxes")

    @classmethod
    def from_boxes(cls, boxes: Iterable[Box], names: Sequence[str] | None = None) -> "BoxSet":
        boxes = list(boxes)
        if not boxes:
            return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), names)
        arr = np.array([(b.x, b.y, b.hx, b.hy, b.yaw, b.z0, b.z1) for b in boxes], dtype=float)
        return cls(arr[:, 0:2], arr[:, 2:4], arr[:, 4], arr[:, 5:7], names)

    @staticmethod
    def concat(*sets: "BoxSet") -> "BoxSet":
        return BoxSet(
            np.concatenate([s.centers for s in sets]),
            np.concatenate([s.halves for s in sets]),
            np.concatenate([s.yaws for s in sets]),
            np.concatenate([s.zs for s in sets]),
            [n for s in sets for n in s.names],
        )

    def __len__(self) -> int:
        return len(self.centers)

    def __getitem__(self, i: int) -> Box:
        (x, y), (hx, hy), (z0, z1) = self.centers[i], self.halves[i], self.zs[i]
        return Box(float(x), float(y), float(self.yaws[i]), float(hx), float(hy), float(z0), float(z1))

    def __iter__(self) -> Iterator[Box]:
        return (self[i] for i in range(len(self)))

    def rows(self) -> list[Box]:
        """The boxes as scalar `Box` objects (cached), for plain-float loops over small sets."""
        if self._rows is None:
            self._rows = list(self)
        return self._rows

    def subset(self, index: NDArray[np.bool_] | NDArray[np.integer]) -> "BoxSet":
        """Boxes selected by a boolean mask or an index array."""
        idx = np.arange(len(self))[index]
        return BoxSet(self.centers[idx], self.halves[idx], self.yaws[idx], self.zs[idx], [self.names[i] for i in idx])

    def transformed(self, x: float, y: float, yaw: float, dz: float = 0.0) -> "BoxSet":
        """The set moved by the planar rigid transform (rotate by yaw about the origin, then translate)."""
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s], [s, c]])
        return BoxSet(self.centers @ rot.T + (x, y), self.halves, self.yaws + yaw, self.zs + dz, self.names)

    def bounds(self) -> np.ndarray:
        """(xmin, ymin, zmin, xmax, ymax, zmax) over all boxes (the set must be non-empty; cached)."""
        if self._bounds is None:
            ex, ey = rotated_half_extent(self.halves[:, 0], self.halves[:, 1], self.yaws)
            self._bounds = np.array([
                np.min(self.centers[:, 0] - ex), np.min(self.centers[:, 1] - ey), np.min(self.zs[:, 0]),
                np.max(self.centers[:, 0] + ex), np.max(self.centers[:, 1] + ey), np.max(self.zs[:, 1]),
            ])
        return self._bounds

    def near(self, bounds: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """bool (N,): boxes whose bounding boxes meet `bounds` (a cheap pre-filter for the exact tests)."""
        ex, ey = rotated_half_extent(self.halves[:, 0], self.halves[:, 1], self.yaws)
        return (
            (self.centers[:, 0] - ex < bounds[3] + margin) & (self.centers[:, 0] + ex > bounds[0] - margin)
            & (self.centers[:, 1] - ey < bounds[4] + margin) & (self.centers[:, 1] + ey > bounds[1] - margin)
            & (self.zs[:, 0] < bounds[5] + margin) & (self.zs[:, 1] > bounds[2] - margin)
        )

    def hits(self, shape: Shape, margin: float = 0.0) -> np.ndarray:
        """bool (N,): which boxes collide with `shape`."""
        zok = z_overlap(self.zs[:, 0], self.zs[:, 1], shape.z0, shape.z1, margin)
        if isinstance(shape, Box):
            planar = obb_overlap(
                self.centers, self.halves, self.yaws, (shape.x, shape.y), (shape.hx, shape.hy), shape.yaw, margin
            )
        elif isinstance(shape, Disc):
            planar = disc_obb_overlap((shape.x, shape.y), shape.r, self.centers, self.halves, self.yaws, margin)
        elif isinstance(shape, Polygon):
            planar = polygon_obb_overlap(shape.vertices, self.centers, self.halves, self.yaws, margin)
        else:
            raise TypeError(f"not a shape: {type(shape).__name__}")
        return zok & planar

    def any_hit(self, shape: Shape, margin: float = 0.0) -> bool:
        """Whether any box collides with `shape`: bounding-box reject, then plain floats for small sets."""
        if not len(self):
            return False
        bx0, by0, bz0, bx1, by1, bz1 = self.bounds().tolist()
        if isinstance(shape, Box):
            sx0, sy0, sx1, sy1 = shape.aabb()
        elif isinstance(shape, Disc):
            sx0, sy0, sx1, sy1 = shape.x - shape.r, shape.y - shape.r, shape.x + shape.r, shape.y + shape.r
        else:
            (sx0, sy0), (sx1, sy1) = shape.vertices.min(axis=0), shape.vertices.max(axis=0)
        if (sx0 >= bx1 + margin or bx0 >= sx1 + margin or sy0 >= by1 + margin or by0 >= sy1 + margin
                or shape.z0 >= bz1 + margin or bz0 >= shape.z1 + margin):
            return False
        if isinstance(shape, Box) and len(self) <= 16:
            return any(
                r.z0 < shape.z1 + margin and shape.z0 < r.z1 + margin and box_box_overlap(r, shape, margin)
                for r in self.rows()
            )
        return bool(np.any(self.hits(shape, margin)))

    def pairwise(self, other: "BoxSet", margin: float = 0.0) -> np.ndarray:
        """bool (N, M): box i of self collides with box j of other."""
        zok = z_overlap(self.zs[:, None, 0], self.zs[:, None, 1], other.zs[None, :, 0], other.zs[None, :, 1], margin)
        planar = obb_overlap(
            self.centers[:, None],
            self.halves[:, None],
            self.yaws[:, None],
            other.centers[None],
            other.halves[None],
            other.yaws[None],
            margin,
        )
        return zok & planar

    def any_pairwise(self, other: "BoxSet", margin: float = 0.0) -> bool:
        """Whether any box of self collides with any box of other (bounding-box pre-filtered)."""
        if not (len(self) and len(other)):
            return False
        close = other.near(self.bounds(), margin)
        if not np.any(close):
            return False
        other = other.subset(close)
        mine = self.near(other.bounds(), margin)
        return bool(np.any(mine)) and bool(np.any(self.subset(mine).pairwise(other, margin)))

    def __repr__(self) -> str:
        return f"BoxSet({len(self)} boxes)"
