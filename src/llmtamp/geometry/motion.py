"""SE(2) motion planning for a rigid planar footprint among fixed 2.5D boxes: a lazy PRM on a k-d tree.

The obstacles never move during a run (base motion ignores movable objects), so one roadmap per scene serves
every query: it is sampled once from the planner's own ``numpy.random.Generator``, nodes are collision-free,
edges are checked lazily (only those on a candidate shortest path) and cached. A query first tries the straight
edge; otherwise it links both ends to their nearest roadmap nodes and runs A*, repairing the path until
every edge on it is verified; when the ends stay disconnected the roadmap grows (doubling) up to `max_nodes`.
The result is shortcut-smoothed. Edges are collision-checked at (`step`, `yaw_step`) resolution; a replay that
re-interpolates the waypoints with ``interpolate_path`` at the same resolution checks exactly the same confs. This is probabilistically complete: a solvable query fails only when the free
space has passages too narrow for `max_nodes` samples.

API:

- ``FootprintPlanner(footprint: BoxSet, obstacles: BoxSet, limits=(xmin, ymin, xmax, ymax), rng,
  step=EDGE_STEP, yaw_step=EDGE_YAW_STEP, yaw_weight=0.3, neighbours=12, initial_nodes=300, max_nodes=4800)``;
  `footprint` is given in the robot frame (z-intervals included; boxes are tested with their heights).
- ``planner.free(confs (M, 3)) -> bool (M,)``: inside the limits and clear of every obstacle (the same as
  ``footprint_free(footprint, obstacles, limits, confs)``, which needs no planner).
- ``planner.edge_free(a, b) -> bool``: the interpolated straight SE(2) edge is free.
- ``planner.plan(q1, q2) -> (K, 3) array | None``: waypoints from q1 to q2 (both must be free).
- ``interpolate_path(path, step, yaw_step) -> (M, 3)``; ``path_length(path) -> float`` (planar metres).
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from llmtamp.geometry.shapes import Box, BoxSet, box_box_overlap, obb_overlap, z_overlap


EDGE_STEP = 0.02  # edges are checked at this resolution (m, rad); replays must use the same to agree
EDGE_YAW_STEP = 0.05


def _wrap(angle: ArrayLike) -> np.ndarray:
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def interpolate_path(path: np.ndarray, step: float = 0.05, yaw_step: float = 0.1) -> np.ndarray:
    """Resample SE(2) waypoints so consecutive confs differ by <= step (xy) and <= yaw_step (yaw)."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        dyaw = float(_wrap(b[2] - a[2]))
        n = max(1, int(math.ceil(max(math.hypot(*(b[:2] - a[:2])) / step, abs(dyaw) / yaw_step))))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        seg = a + t * np.array([b[0] - a[0], b[1] - a[1], dyaw])
        seg[:, 2] = _wrap(seg[:, 2])
        out.append(seg)
    return np.concatenate(out)


def path_length(path: np.ndarray) -> float:
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    return float(np.sum(np.hypot(*np.diff(path[:, :2], axis=0).T))) if len(path) > 1 else 0.0


def footprint_free(
    footprint: BoxSet, obstacles: BoxSet, limits: tuple[float, float, float, float], confs: np.ndarray
) -> np.ndarray:
    """bool (M,): the footprint at each conf (x, y, yaw) is inside the limits and clear of the obstacles."""
    confs = np.asarray(confs, dtype=float).reshape(-1, 3)
    xmin, ymin, xmax, ymax = limits
    ok = (confs[:, 0] >= xmin) & (confs[:, 0] <= xmax) & (confs[:, 1] >= ymin) & (confs[:, 1] <= ymax)
    if not len(obstacles) or not np.any(ok):
        return ok
    fp = footprint
    if len(confs) == 1 and len(fp) * len(obstacles) <= 32:  # plain floats beat numpy's per-call overhead
        x, y, yaw = confs[0].tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        obs = obstacles.rows()
        for a in fp.rows():
            moved = Box(x + c * a.x - s * a.y, y + s * a.x + c * a.y, a.yaw + yaw, a.hx, a.hy, a.z0, a.z1)
            if any(moved.z0 < b.z1 and b.z0 < moved.z1 and box_box_overlap(moved, b) for b in obs):
                ok[0] = False
                break
        return ok
    c, s = np.cos(confs[:, 2]), np.sin(confs[:, 2])
    lx, ly = fp.centers[:, 0], fp.centers[:, 1]
    cx = confs[:, None, 0] + c[:, None] * lx - s[:, None] * ly
    cy = confs[:, None, 1] + s[:, None] * lx + c[:, None] * ly
    centers = np.stack([cx, cy], axis=-1)[:, :, None]  # (M, F, 1, 2)
    yaws = (confs[:, None, 2] + fp.yaws)[:, :, None]  # (M, F, 1)
    planar = obb_overlap(centers, fp.halves[None, :, None], yaws, obstacles.centers[None, None],
                         obstacles.halves[None, None], obstacles.yaws[None, None])
    zok = z_overlap(fp.zs[:, None, 0], fp.zs[:, None, 1], obstacles.zs[None, :, 0], obstacles.zs[None, :, 1])
    return ok & ~np.any(planar & zok[None], axis=(1, 2))


class FootprintPlanner:
    """Lazy PRM for one footprint in one fixed scene; see the module docstring."""

    def __init__(
        self,
        footprint: BoxSet,
        obstacles: BoxSet,
        limits: tuple[float, float, float, float],
        rng: np.random.Generator,
        step: float = EDGE_STEP,
        yaw_step: float = EDGE_YAW_STEP,
        yaw_weight: float = 0.3,
        neighbours: int = 12,
        initial_nodes: int = 300,
        max_nodes: int = 4800,
    ):
        self.footprint = footprint
        self.obstacles = obstacles
        xmin, ymin, xmax, ymax = (float(v) for v in limits)
        self.limits = (xmin, ymin, xmax, ymax)
        self.rng = rng
        self.step, self.yaw_step, self.yaw_weight = step, yaw_step, yaw_weight
        self.neighbours = neighbours
        self.initial_nodes, self.max_nodes = initial_nodes, max_nodes
        self._nodes = np.zeros((0, 3))
        self._tree: cKDTree | None = None
        self._adj: dict[int, list[tuple[int, float]]] = {}
        self._edge_ok: dict[tuple[int, int], bool] = {}
        # Obstacles whose z-range meets the footprint's: the others can never collide.
        zlo, zhi = footprint.zs[:, 0].min(initial=0.0), footprint.zs[:, 1].max(initial=0.0)
        self._relevant = obstacles.subset(z_overlap(obstacles.zs[:, 0], obstacles.zs[:, 1], zlo, zhi))

    # ------------------------------------------------------------------ collision
    def free(self, confs: np.ndarray) -> np.ndarray:
        return footprint_free(self.footprint, self._relevant, self.limits, confs)

    def edge_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        return bool(np.all(self.free(interpolate_path(np.stack([a, b]), self.step, self.yaw_step))))

    # ------------------------------------------------------------------ roadmap
    def _embed(self, confs: np.ndarray) -> np.ndarray:
        confs = np.asarray(confs, dtype=float).reshape(-1, 3)
        w = self.yaw_weight
        return np.column_stack([confs[:, 0], confs[:, 1], w * np.cos(confs[:, 2]), w * np.sin(confs[:, 2])])

    def _grow(self, count: int) -> None:
        """Add `count` free samples and rebuild the k-nearest-neighbour graph over the roadmap."""
        xmin, ymin, xmax, ymax = self.limits
        added = []
        needed = count
        for _ in range(50):
            if needed <= 0:
                break
            batch = np.column_stack(
                [
                    self.rng.uniform(xmin, xmax, 2 * needed),
                    self.rng.uniform(ymin, ymax, 2 * needed),
                    self.rng.uniform(-math.pi, math.pi, 2 * needed),
                ]
            )
            good = batch[self.free(batch)][:needed]
            added.append(good)
            needed -= len(good)
        self._nodes = np.concatenate([self._nodes, *added])
        n = len(self._nodes)
        self._adj = {i: [] for i in range(n)}
        if n < 2:
            self._tree = None
            return
        self._tree = cKDTree(self._embed(self._nodes))
        dist, idx = self._tree.query(self._embed(self._nodes), k=min(self.neighbours + 1, n))
        for i in range(n):
            for d, j in zip(dist[i, 1:], idx[i, 1:]):
                self._adj[i].append((int(j), float(d)))
                self._adj[int(j)].append((i, float(d)))

    def _check(self, i: int, j: int, confs: np.ndarray) -> bool:
        key = (i, j) if i < j else (j, i)
        if key not in self._edge_ok:
            self._edge_ok[key] = self.edge_free(confs[i], confs[j])
        return self._edge_ok[key]

    def _with_ends(self, tree: cKDTree, ends: np.ndarray) -> dict[int, list[tuple[int, float]]]:
        """The roadmap graph plus the two query ends (indices n and n + 1) linked to their nearest nodes."""
        n = len(self._nodes)
        adj = dict(self._adj)
        dist, idx = tree.query(self._embed(ends), k=min(self.neighbours, n))
        for e in range(2):
            adj[n + e] = []
            for d, j in zip(np.atleast_1d(dist[e]), np.atleast_1d(idx[e])):
                j = int(j)
                adj[n + e].append((j, float(d)))
                adj[j] = adj[j] + [(n + e, float(d))]
        return adj

    def _shortest(
        self, adj: dict[int, list[tuple[int, float]]], src: int, dst: int, confs: np.ndarray
    ) -> list[int] | None:
        """A* (straight-line heuristic in the embedding, admissible for these edge weights) with lazy edge
        checks: verify the found path, drop its bad edges, search again."""
        emb = self._embed(confs)
        goal = emb[dst]
        h = np.linalg.norm(emb - goal, axis=1).tolist()
        while True:
            best = {src: 0.0}
            parent = {src: -1}
            heap = [(h[src], 0.0, src)]
            done = set()
            while heap:
                _, d, u = heapq.heappop(heap)
                if u in done:
                    continue
                done.add(u)
                if u == dst:
                    break
                for v, w in adj[u]:
                    key = (u, v) if u < v else (v, u)
                    if self._edge_ok.get(key, True) is False:
                        continue
                    nd = d + w
                    if nd < best.get(v, math.inf):
                        best[v] = nd
                        parent[v] = u
                        heapq.heappush(heap, (nd + h[v], nd, v))
            if dst not in done:
                return None
            path = [dst]
            while parent[path[-1]] != -1:
                path.append(parent[path[-1]])
            path.reverse()
            if all(self._check(a, b, confs) for a, b in zip(path[:-1], path[1:])):
                return path

    def _shortcut(self, path: np.ndarray) -> np.ndarray:
        out = [path[0]]
        i = 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not self.edge_free(path[i], path[j]):
                j -= 1
            out.append(path[j])
            i = j
        return np.array(out)

    def plan(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray | None:
        q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
        if not np.all(self.free(np.stack([q1, q2]))):
            return None
        if self.edge_free(q1, q2):
            return np.stack([q1, q2])
        while True:
            n = len(self._nodes)
            if self._tree is not None:
                confs = np.concatenate([self._nodes, q1[None], q2[None]])
                found = self._shortest(self._with_ends(self._tree, np.stack([q1, q2])), n, n + 1, confs)
                # Query-end edges are keyed by node index: they must not outlive this query.
                for key in [key for key in self._edge_ok if key[1] >= n]:
                    del self._edge_ok[key]
                if found is not None:
                    return self._shortcut(confs[found])
            if n >= self.max_nodes:
                return None
            self._grow(self.initial_nodes if n == 0 else min(n, self.max_nodes - n))
            if len(self._nodes) == n:
                return None  # no free samples at all
