"""Connected regions of the free space of the rover's base disc, on a grid: a quick, exact "no" to reachability.

Every motion of the whole rover is also a motion of its base disc, so two places in different regions of the
disc's free space can never be joined. A grid cell counts as free when a disc smaller by the cell's
half-diagonal is free at the cell's centre: then every point of any collision-free path lies in a free cell,
and a continuous path crosses from cell to neighbouring cell (8-connectivity), so the grid never separates two
places that a real motion could join.
"""

from __future__ import annotations

import math

import numpy as np

from llmtamp.domains.rovers import scene as S
from llmtamp.geometry.shapes import BoxSet, disc_obb_overlap, rotated_half_extent, z_overlap


class DiscRegions:
    """Region label per grid cell (0 = blocked) for the base disc among `obstacles`."""

    def __init__(self, obstacles: BoxSet, cell: float = 0.025):
        self.cell = cell
        radius = S.ROVER_RADIUS - cell * math.sqrt(2.0) / 2.0
        low = obstacles.subset(z_overlap(obstacles.zs[:, 0], obstacles.zs[:, 1], *S.ROVER_DISC_Z))
        n = math.ceil(2 * S.LIMIT / cell)
        self.origin = -S.LIMIT
        centres = self.origin + (np.arange(n) + 0.5) * cell
        blocked = np.zeros((n, n), dtype=bool)
        ex, ey = (np.asarray(e) for e in rotated_half_extent(low.halves[:, 0], low.halves[:, 1], low.yaws))
        for b in range(len(low)):  # each box only against the cells near it
            (x, y), rx, ry = low.centers[b], ex[b] + radius, ey[b] + radius
            i0, i1 = np.searchsorted(centres, [x - rx, x + rx])
            j0, j1 = np.searchsorted(centres, [y - ry, y + ry])
            if i1 <= i0 or j1 <= j0:
                continue
            xs, ys = np.meshgrid(centres[i0:i1], centres[j0:j1], indexing="ij")
            pts = np.stack([xs, ys], axis=-1)
            blocked[i0:i1, j0:j1] |= disc_obb_overlap(pts, radius, low.centers[b], low.halves[b], low.yaws[b])
        self.labels, self.count = _label_regions(~blocked)
        self.n = n

    def label(self, xy: np.ndarray) -> int:
        """Region of the cell holding xy (0 outside the floor or in a blocked cell)."""
        i = int((xy[0] - self.origin) // self.cell)
        j = int((xy[1] - self.origin) // self.cell)
        if not (0 <= i < self.n and 0 <= j < self.n):
            return 0
        return int(self.labels[i, j])

    def reaches_within(self, start: np.ndarray, xy: tuple[float, float], radius: float) -> bool:
        """Whether start's region has a cell closer than `radius` (plus the cell's half-diagonal) to xy; when it
        has none, no configuration reachable from start is within `radius` of xy."""
        label = self.label(start)
        if label == 0:
            return True  # no claim about an unlabelled start
        centres = _cell_centres(self)
        reach = radius + self.cell * math.sqrt(2.0) / 2.0
        i0, i1 = np.searchsorted(centres, [xy[0] - reach, xy[0] + reach])
        j0, j1 = np.searchsorted(centres, [xy[1] - reach, xy[1] + reach])
        xs, ys = np.meshgrid(centres[i0:i1] - xy[0], centres[j0:j1] - xy[1], indexing="ij")
        return bool(np.any((self.labels[i0:i1, j0:j1] == label) & (np.hypot(xs, ys) <= reach)))

    def separated(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when no motion can join a and b (different disc regions); False means "maybe"."""
        la, lb = self.label(a), self.label(b)
        return la != lb and la != 0 and lb != 0


def _label_regions(free: np.ndarray) -> tuple[np.ndarray, int]:
    """8-connected components of a boolean grid (labels from 1, 0 = not free), by runs of free cells per row."""
    parent: list[int] = []

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    rows: list[list[tuple[int, int, int]]] = []  # per row: (start, end, run id)
    previous: list[tuple[int, int, int]] = []
    for row in free:
        edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(np.int8), [0]])))
        current = []
        for start, end in zip(edges[::2].tolist(), edges[1::2].tolist()):
            run = len(parent)
            parent.append(run)
            for ps, pe, pid in previous:  # diagonal neighbours count: runs touch when [ps, pe) meets [start-1, end+1)
                if ps <= end and pe >= start:
                    ra, rb = find(run), find(pid)
                    if ra != rb:
                        parent[max(ra, rb)] = min(ra, rb)
            current.append((start, end, run))
        rows.append(current)
        previous = current
    roots: dict[int, int] = {}
    labels = np.zeros(free.shape, dtype=np.int32)
    for i, runs in enumerate(rows):
        for start, end, run in runs:
            labels[i, start:end] = roots.setdefault(find(run), len(roots) + 1)
    return labels, len(roots)


def _cell_centres(regions: DiscRegions) -> np.ndarray:
    return regions.origin + (np.arange(regions.n) + 0.5) * regions.cell
