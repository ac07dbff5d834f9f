"""Sight lines in 2.5D: segments (thin rays) and view pyramids against boxes with a z-interval.

A box of a `BoxSet` is a vertical prism (oriented rectangle x [z0, z1]), so a sight line is blocked by it only
where the line passes through that height band: a horizontal ray at 0.30 m never touches a 0.10 m wall, and a
view pyramid that descends to 0.10 m only at its target never touches low structures elsewhere. Overlap is
strict, as in `shapes` (touching is not a hit).

- `segments_hit_boxes(p0, p1, boxes, radius)`: slab test of 3D segments against every box.
- `Pyramid`: apex plus a planar quadrilateral base (a camera's view of a target's near face).
- `view_of_box(camera, yaw, box, hfov, vfov, depth)`: whether a box lies wholly inside a forward camera's
  field of view, and the pyramid from the camera to the box's near face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from llmtamp.geometry.shapes import Box, BoxSet, rotated_half_extent

_EPS = 1e-12


def segments_hit_boxes(p0: np.ndarray, p1: np.ndarray, boxes: BoxSet, radius: float = 0.0) -> np.ndarray:
    """bool (S, N): segment s (3D endpoints p0[s], p1[s]) passes through the interior of box n.

    `radius` thickens the segment (the box is grown by it on every side: a conservative cylinder test).
    """
    p0 = np.atleast_2d(np.asarray(p0, dtype=float))
    p1 = np.atleast_2d(np.asarray(p1, dtype=float))
    if len(boxes) == 0:
        return np.zeros((len(p0), 0), dtype=bool)
    c, s = np.cos(boxes.yaws), np.sin(boxes.yaws)
    rel = p0[:, None, :2] - boxes.centers[None]  # (S, N, 2)
    d = (p1 - p0)[:, None, :2]
    # Local coordinates along the box axes u = (c, s), v = (-s, c), and z.
    o = np.stack([rel[..., 0] * c + rel[..., 1] * s, -rel[..., 0] * s + rel[..., 1] * c], -1)
    dl = np.stack([d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c], -1)
    lo = np.concatenate([-boxes.halves, boxes.zs[:, :1]], -1)[None] - radius  # (1, N, 3)
    hi = np.concatenate([boxes.halves, boxes.zs[:, 1:]], -1)[None] + radius
    o = np.concatenate([o, np.broadcast_to(p0[:, None, 2:3], o.shape[:-1] + (1,))], -1)
    dl = np.concatenate([dl, np.broadcast_to((p1 - p0)[:, None, 2:3], dl.shape[:-1] + (1,))], -1)
    flat = np.abs(dl) < _EPS
    safe = np.where(flat, 1.0, dl)
    t1, t2 = (lo - o) / safe, (hi - o) / safe
    t_in = np.where(flat, np.where((o > lo) & (o < hi), -np.inf, np.inf), np.minimum(t1, t2))
    t_out = np.where(flat, np.where((o > lo) & (o < hi), np.inf, -np.inf), np.maximum(t1, t2))
    enter = np.maximum(t_in.max(-1), 0.0)
    leave = np.minimum(t_out.min(-1), 1.0)
    return enter < leave


def _box_frames(boxes: BoxSet) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (N, 3), unit axes (N, 3, 3) and half extents (N, 3) of the boxes as 3D oriented boxes."""
    c, s = np.cos(boxes.yaws), np.sin(boxes.yaws)
    zero, one = np.zeros_like(c), np.ones_like(c)
    axes = np.stack([np.stack([c, s, zero], -1), np.stack([-s, c, zero], -1), np.stack([zero, zero, one], -1)], 1)
    centres = np.concatenate([boxes.centers, boxes.zs.mean(-1, keepdims=True)], -1)
    halves = np.concatenate([boxes.halves, (boxes.zs[:, 1:] - boxes.zs[:, :1]) / 2.0], -1)
    return centres, axes, halves


_NEXT = np.array([1, 2, 3, 0])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis, broadcasting (cheaper than np.cross on small arrays)."""
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _bounds_overlap(vertices: np.ndarray, boxes: BoxSet) -> np.ndarray:
    """Broad phase: the axis-aligned bounds of the vertices overlap each box's bounds."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    ex, ey = rotated_half_extent(boxes.halves[:, 0], boxes.halves[:, 1], boxes.yaws)
    c = boxes.centers
    return (
        (c[:, 0] - ex < hi[0]) & (c[:, 0] + ex > lo[0]) & (c[:, 1] - ey < hi[1]) & (c[:, 1] + ey > lo[1])
        & (boxes.zs[:, 0] < hi[2]) & (boxes.zs[:, 1] > lo[2])
    )


def _sat(vertices: np.ndarray, edge_dirs: np.ndarray, face_normals: np.ndarray, boxes: BoxSet) -> np.ndarray:
    centres, box_axes, halves = _box_frames(boxes)
    n = len(boxes)
    cross = _cross(np.asarray(edge_dirs, dtype=float)[None, :, None, :], box_axes[:, None, :, :])  # (N, E, 3, 3)
    axes = np.concatenate(
        [np.broadcast_to(np.asarray(face_normals, dtype=float), (n,) + np.shape(face_normals)), box_axes,
         cross.reshape(n, -1, 3)],
        axis=1,
    )  # (N, A, 3)
    norms = np.linalg.norm(axes, axis=-1)
    usable = norms > 1e-9
    axes = axes / np.where(usable, norms, 1.0)[..., None]
    proj = np.einsum("vd,nad->nav", vertices, axes)  # (N, A, V)
    centre = np.einsum("nd,nad->na", centres, axes)
    radius = np.einsum("nk,nkad->na", halves, np.abs(np.einsum("nkd,nad->nkad", box_axes, axes)))
    separated = (proj.max(-1) <= centre - radius) | (proj.min(-1) >= centre + radius)
    return ~np.any(separated & usable, axis=-1)


@dataclass(frozen=True, eq=False)
class Pyramid:
    """Apex (3,) and base quadrilateral (4, 3), the corners in order around the base."""

    apex: np.ndarray
    base: np.ndarray

    @property
    def vertices(self) -> np.ndarray:
        return np.vstack([self.apex[None], self.base])

    def hits(self, boxes: BoxSet) -> np.ndarray:
        """bool (N,): which boxes the pyramid overlaps."""
        out = np.zeros(len(boxes), dtype=bool)
        vertices = self.vertices
        near = _bounds_overlap(vertices, boxes)
        if not near.any():
            return out
        base = self.base
        base_edges = base[_NEXT] - base
        side_edges = base - self.apex
        edges = np.vstack([side_edges, base_edges])
        normals = np.vstack([_cross(side_edges, side_edges[_NEXT]), _cross(base_edges[:1], base_edges[1:2])])
        idx = np.flatnonzero(near)
        out[idx] = _sat(vertices, edges, normals, boxes.subset(idx))
        return out

    def footprint(self) -> np.ndarray:
        """Planar outline (5, 2): apex and base corners, for drawing."""
        return self.vertices[:, :2]


@dataclass(frozen=True)
class View:
    """A forward camera's view of a box: `ok` when the box lies wholly in the field of view within the depth."""

    ok: bool
    reason: str  # "" | "behind" | "outside_fov" | "too_far"
    near_depth: float
    pyramid: Pyramid | None


def view_of_box(
    camera: np.ndarray, yaw: float, box: Box, hfov: float, vfov: float, depth: float
) -> View:
    """View of `box` from a horizontal camera at `camera` (x, y, z) looking along `yaw`.

    The box's extent in the camera frame must fit in the view section at its nearest depth (so from close up a
    tall target's bottom falls out of view); the pyramid runs from the camera to that near face.
    """
    camera = np.asarray(camera, dtype=float)
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-fwd[1], fwd[0]])
    rel = box.corners() - camera[:2]
    d, lat = rel @ fwd, rel @ left
    dmin = float(d.min())
    lo_h, hi_h = box.z0 - camera[2], box.z1 - camera[2]
    if dmin <= 1e-6:
        return View(False, "behind", dmin, None)
    lmin, lmax = float(lat.min()), float(lat.max())
    lv, hv = np.array([lmin, lmax, lmax, lmin]), np.array([lo_h, lo_h, hi_h, hi_h])
    base = np.column_stack([camera[:2] + dmin * fwd + lv[:, None] * left, camera[2] + hv])
    pyramid = Pyramid(camera.copy(), base)
    if dmin > depth:
        return View(False, "too_far", dmin, pyramid)
    wide, high = dmin * math.tan(hfov / 2.0), dmin * math.tan(vfov / 2.0)
    inside = max(abs(lmin), abs(lmax)) <= wide and max(abs(lo_h), abs(hi_h)) <= high
    return View(inside, "" if inside else "outside_fov", dmin, pyramid)
