"""Swept volumes as unions of 2.5D boxes: a rigid box set carried along a path, and slanted links.

A *frame* is ``(x, y, z, yaw)``: a yaw rotation about z then a translation. Rigid attachments (a gripper, a held
block) are a ``BoxSet`` in their own frame; carrying them along a path of frames gives the union of the moved
copies, which is what collision tests need. Paths are sampled finely enough (``step`` metres of the translation,
``yaw_step`` radians of rotation) that 2 cm parts cannot tunnel through thin obstacles.

API:

- ``place(local: BoxSet, frame) -> BoxSet``: the attachment at one frame.
- ``interpolate(frames (K, 4), step=0.01, yaw_step=0.05) -> (M, 4)``: a polyline of frames resampled so that
  consecutive frames differ by at most `step` in position and `yaw_step` in yaw (yaw takes the short way).
- ``sweep(local: BoxSet, frames (M, 4)) -> BoxSet``: the union over all frames, vectorized.
- ``lift(local: BoxSet, frame, dz) -> BoxSet``: the exact sweep of a straight vertical motion (z-ranges grow).
- ``link(a (3,) | (M, 3), b (3,) | (M, 3), width, pieces) -> BoxSet``: slanted straight links from a to b, each
  a staircase of `pieces` boxes with the z-range of its own part of the segment (padded by width / 2).
- ``compose(frame, local_frame) -> frame``: frame of a child given in its parent's frame.
"""

from __future__ import annotations

import math

import numpy as np

from llmtamp.geometry.shapes import BoxSet


def _wrap(angle: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def compose(frame: tuple[float, float, float, float], local: tuple[float, float, float, float]) -> tuple:
    """The world frame of `local` expressed in `frame`."""
    x, y, z, yaw = frame
    lx, ly, lz, lyaw = local
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + c * lx - s * ly, y + s * lx + c * ly, z + lz, float(_wrap(yaw + lyaw)))


def place(local: BoxSet, frame: tuple[float, float, float, float]) -> BoxSet:
    x, y, z, yaw = frame
    return local.transformed(x, y, yaw, dz=z)


def interpolate(frames: np.ndarray, step: float = 0.01, yaw_step: float = 0.05) -> np.ndarray:
    """Resample a polyline of frames so no gap exceeds `step` (position) or `yaw_step` (yaw)."""
    frames = np.asarray(frames, dtype=float).reshape(-1, 4)
    if len(frames) == 1:
        return frames.copy()
    out = [frames[:1]]
    for a, b in zip(frames[:-1], frames[1:]):
        dyaw = float(_wrap(b[3] - a[3]))
        n = max(1, int(math.ceil(max(float(np.linalg.norm(b[:3] - a[:3])) / step, abs(dyaw) / yaw_step))))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        seg = a + t * np.concatenate([b[:3] - a[:3], [dyaw]])
        seg[:, 3] = _wrap(seg[:, 3])
        out.append(seg)
    return np.concatenate(out)


def sweep(local: BoxSet, frames: np.ndarray) -> BoxSet:
    """Union of `local` placed at every frame (M frames x N boxes, in frame-major order)."""
    frames = np.asarray(frames, dtype=float).reshape(-1, 4)
    m, n = len(frames), len(local)
    c, s = np.cos(frames[:, 3]), np.sin(frames[:, 3])
    lx, ly = local.centers[:, 0], local.centers[:, 1]
    cx = frames[:, None, 0] + c[:, None] * lx[None] - s[:, None] * ly[None]
    cy = frames[:, None, 1] + s[:, None] * lx[None] + c[:, None] * ly[None]
    centers = np.stack([cx, cy], axis=-1).reshape(m * n, 2)
    halves = np.broadcast_to(local.halves, (m, n, 2)).reshape(m * n, 2)
    yaws = (frames[:, None, 3] + local.yaws[None]).reshape(m * n)
    zs = (local.zs[None] + frames[:, None, 2:3]).reshape(m * n, 2)
    return BoxSet(centers, halves, yaws, zs, local.names * m)


def lift(local: BoxSet, frame: tuple[float, float, float, float], dz: float) -> BoxSet:
    """Exact sweep of `local` at `frame` moved straight up by `dz` >= 0: each box's z-range grows by dz."""
    placed = place(local, frame)
    return BoxSet(placed.centers, placed.halves, placed.yaws, placed.zs + np.array([0.0, dz]), placed.names)


def link(a: np.ndarray, b: np.ndarray, width: float, pieces: int = 4, name: str = "link") -> BoxSet:
    """Straight links of square cross-section `width` from a to b, as `pieces` boxes each.

    `a` and `b` are (3,) or (M, 3) (broadcast): M links give M * pieces boxes, link-major.
    """
    a, b = np.broadcast_arrays(np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float)))
    m = len(a)
    d = b - a  # (M, 3)
    planar = np.hypot(d[:, 0], d[:, 1])
    yaw = np.where(planar > 1e-12, np.arctan2(d[:, 1], d[:, 0]), 0.0)
    t0 = np.arange(pieces) / pieces
    t1 = (np.arange(pieces) + 1) / pieces
    mid = a[:, None, :2] + ((t0 + t1) / 2)[None, :, None] * d[:, None, :2]  # (M, P, 2)
    half_len = np.repeat(planar / pieces / 2 + width / 2, pieces)
    za = a[:, None, 2] + t0[None] * d[:, None, 2]
    zb = a[:, None, 2] + t1[None] * d[:, None, 2]
    zs = np.stack([np.minimum(za, zb) - width / 2, np.maximum(za, zb) + width / 2], axis=-1).reshape(m * pieces, 2)
    halves = np.column_stack([half_len, np.full(m * pieces, width / 2)])
    return BoxSet(mid.reshape(m * pieces, 2), halves, np.repeat(yaw, pieces), zs, [name] * (m * pieces))
