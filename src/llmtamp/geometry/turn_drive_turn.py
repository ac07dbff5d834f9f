"""Turn-drive-turn motion for a base in SE(2): rotate in place, drive straight (forwards or backwards), rotate.

Paths are waypoint arrays (K, 3) of (x, y, theta) in which each leg is a pure rotation or a pure translation;
`densify` samples them for collision checks. `TurnDriveTurnPlanner` connects two configurations directly when
it can, else through a roadmap whose nodes are places where the base can turn on the spot: between nodes it
drives straight, so any heading change happens where it is safe. The roadmap grows (more nodes) when a query
fails, so two configurations in the same free region connect with probability going to one.

The collision function is the caller's: `collides(confs (N, 3)) -> bool (N,)`, vectorized.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

CollisionFn = Callable[[np.ndarray], np.ndarray]

TWO_PI = 2.0 * math.pi


def wrap(angle: float | np.ndarray) -> float | np.ndarray:
    """Angle in [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % TWO_PI - math.pi


def densify(waypoints: np.ndarray, step: float, angle_step: float) -> np.ndarray:
    """Configurations along the path (M, 3), at most `step` metres / `angle_step` radians apart, endpoints kept."""
    waypoints = np.asarray(waypoints, dtype=float)
    parts = [waypoints[:1]]
    for a, b in itertools.pairwise(waypoints):
        dtheta = float(wrap(b[2] - a[2]))
        dist = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(1, math.ceil(max(dist / step, abs(dtheta) / angle_step)))
        t = np.arange(1, n + 1)[:, None] / n
        seg = a + t * np.array([b[0] - a[0], b[1] - a[1], dtheta])
        parts.append(seg)
    out = np.vstack(parts)
    out[:, 2] = wrap(out[:, 2])
    return out


def _turn_delta(theta_from: float | np.ndarray, theta_to: float | np.ndarray, direction: int) -> np.ndarray:
    """Signed rotation from one heading to another: the short way (0), counter-clockwise (+1) or clockwise (-1)."""
    delta = np.asarray(wrap(np.asarray(theta_to) - np.asarray(theta_from)), dtype=float)
    if direction > 0:
        delta = np.where(delta < 0, delta + TWO_PI, delta)
    elif direction < 0:
        delta = np.where(delta > 0, delta - TWO_PI, delta)
    return delta


def turn_in_place(q: np.ndarray, theta: float, direction: int = 0) -> np.ndarray:
    """Waypoints rotating q to heading theta: the short way (direction 0), counter-clockwise (+1) or clockwise (-1).

    A rotation of more than pi is split in two legs so that `densify` (which takes the short way) follows it.
    """
    delta = float(_turn_delta(q[2], theta, direction))
    if abs(delta) < math.pi - 1e-6:
        return np.array([q, [q[0], q[1], q[2] + delta]])
    return np.array([q, [q[0], q[1], q[2] + delta / 2.0], [q[0], q[1], q[2] + delta]])


def drive_heading(p1: np.ndarray, p2: np.ndarray, backwards: bool) -> float:
    """Heading of a straight drive from p1 to p2 (pointing back when reversing)."""
    heading = math.atan2(p2[1] - p1[1], p2[0] - p1[0])
    return float(wrap(heading + math.pi)) if backwards else heading


def turn_drive_turn(q1: np.ndarray, q2: np.ndarray, backwards: bool = False,
                    directions: tuple[int, int] = (0, 0)) -> np.ndarray:
    """Waypoints of the three-leg path from q1 to q2."""
    q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
    if math.hypot(q2[0] - q1[0], q2[1] - q1[1]) < 1e-9:
        return turn_in_place(q1, q2[2], directions[0])
    heading = drive_heading(q1, q2, backwards)
    first = turn_in_place(q1, heading, directions[0])
    mid = np.array([q2[0], q2[1], first[-1, 2]])
    last = turn_in_place(mid, q2[2], directions[1])
    return np.vstack([first, last])


def path_length(waypoints: np.ndarray) -> float:
    """Planar distance driven along the path."""
    w = np.asarray(waypoints, dtype=float)
    return float(np.sum(np.hypot(np.diff(w[:, 0]), np.diff(w[:, 1]))))


@dataclass
class _Roadmap:
    nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    adjacency: list[dict[int, float]] = field(default_factory=list)
    component: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


class TurnDriveTurnPlanner:
    """Turn-drive-turn paths against fixed obstacles, with a growing roadmap of turn-safe places.

    `bounds` = (xmin, xmax, ymin, ymax) for node samples; `rng` drives all sampling. Paths are checked every
    `step` metres / `angle_step` radians, so a collision function with a clearance margin at least as large as the
    motion between two samples makes them free in between too. `spin_free(xy)` (optional) says where the base
    can turn on the spot; without it that is checked at every `angle_step`. The roadmap starts with
    `first_batch` samples and grows by `batch_nodes` up to `max_nodes` when a query fails.
    """

    def __init__(
        self,
        collides: CollisionFn,
        bounds: tuple[float, float, float, float],
        rng: np.random.Generator,
        step: float = 0.04,
        angle_step: float = 0.04,
        batch_nodes: int = 150,
        max_nodes: int = 1200,
        neighbours: int = 10,
        connect_radius: float = 1.5,
        first_batch: int = 500,
        spin_free: Callable[[np.ndarray], np.ndarray] | None = None,
    ):
        self.collides = collides
        self.bounds = tuple(float(b) for b in bounds)
        self.rng = rng
        self.step, self.angle_step = step, angle_step
        self.batch_nodes, self.max_nodes = batch_nodes, max_nodes
        self.neighbours, self.connect_radius = neighbours, connect_radius
        self.first_batch = first_batch
        self._spin_free = spin_free
        self._map = _Roadmap()
        self._headings = np.arange(0.0, TWO_PI, angle_step)
        self._start_components: dict[tuple, set[int]] = {}
        self._no_drive: set[tuple] = set()  # (to_node, x, y, components) with no free drive to the roadmap

    # ------------------------------------------------------------------------------------------ checks
    def _paths_free(self, paths: list[np.ndarray]) -> np.ndarray:
        """bool per path, with one collision call for all of them."""
        if not paths:
            return np.zeros(0, dtype=bool)
        dense = [densify(p, self.step, self.angle_step) for p in paths]
        hits = self.collides(np.vstack(dense))
        starts = np.cumsum([0] + [len(d) for d in dense[:-1]])
        return ~np.logical_or.reduceat(hits, starts)

    def _turn_safe(self, xy: np.ndarray) -> np.ndarray:
        """bool (N,): the base can spin a full turn at each point (the caller's test, else sampled headings)."""
        if self._spin_free is not None:
            return self._spin_free(xy)
        h = len(self._headings)
        confs = np.column_stack([np.repeat(xy, h, axis=0), np.tile(self._headings, len(xy))])
        return ~np.any(self.collides(confs).reshape(len(xy), h), axis=1)

    # ------------------------------------------------------------------------------------------ roadmap
    def _legs_free(self, starts: np.ndarray, deltas: np.ndarray) -> np.ndarray:
        """bool (L,): each straight leg starts[l] -> starts[l] + deltas[l] in (x, y, theta) is collision-free."""
        steps = np.maximum(np.hypot(deltas[:, 0], deltas[:, 1]) / self.step, np.abs(deltas[:, 2]) / self.angle_step)
        counts = np.maximum(1, np.ceil(steps - 1e-9).astype(int)) + 1
        leg = np.repeat(np.arange(len(starts)), counts)
        first = np.cumsum(counts) - counts
        t = (np.arange(counts.sum()) - first[leg]) / (counts[leg] - 1)
        return ~np.logical_or.reduceat(self.collides(starts[leg] + t[:, None] * deltas[leg]), first)

    def _drives_free(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """bool (E,): straight drives a[e] -> b[e] facing the direction of travel are collision-free."""
        delta = b - a
        heading = np.arctan2(delta[:, 1], delta[:, 0])
        return self._legs_free(np.column_stack([a, heading]), np.column_stack([delta, np.zeros(len(a))]))

    def _grow(self) -> bool:
        """Add a batch of turn-safe nodes and their straight-drive edges; False when the roadmap is full."""
        old = len(self._map.nodes)
        if old >= self.max_nodes:
            return False
        xmin, xmax, ymin, ymax = self.bounds
        size = self.first_batch if old == 0 else self.batch_nodes
        cand = self.rng.uniform((xmin, ymin), (xmax, ymax), size=(size, 2))
        new = cand[self._turn_safe(cand)]
        nodes = np.vstack([self._map.nodes, new])
        self._map.nodes = nodes
        self._map.adjacency.extend({} for _ in range(len(new)))
        ii, jj = [], []
        for i in range(max(old, 1), len(nodes)):
            dist = np.hypot(*(nodes[:i] - nodes[i]).T)
            order = np.argsort(dist)[: self.neighbours]
            order = order[dist[order] <= self.connect_radius]
            ii += [i] * len(order)
            jj += order.tolist()
        if ii:
            ii_a, jj_a = np.array(ii), np.array(jj)
            free = self._drives_free(nodes[jj_a], nodes[ii_a])
            for i, j in zip(ii_a[free], jj_a[free]):
                d = float(np.hypot(*(nodes[i] - nodes[j])))
                self._map.adjacency[i][j] = d
                self._map.adjacency[j][i] = d
        self._map.component = self._components()
        self._start_components.clear()
        self._no_drive.clear()
        return True

    def _components(self) -> np.ndarray:
        n = len(self._map.nodes)
        comp = -np.ones(n, dtype=int)
        label = 0
        for s in range(n):
            if comp[s] >= 0:
                continue
            stack = [s]
            comp[s] = label
            while stack:
                u = stack.pop()
                for w in self._map.adjacency[u]:
                    if comp[w] < 0:
                        comp[w] = label
                        stack.append(w)
            label += 1
        return comp

    def _attach(
        self, q: np.ndarray, limit: int = 3, to_node: bool = True, components: set[int] | None = None
    ) -> list[tuple[int, np.ndarray]]:
        """Up to `limit` (node, waypoints) links between q and its nearest nodes (of `components` only, if
        given): turn at q, drive to the node (`to_node`), or drive from the node and turn at q.

        The nearest few nodes go first, and cheap options before costly ones: driving forwards, then backwards,
        then turning the long way round."""
        key = (to_node, q[0], q[1], frozenset(components or ()))
        nodes = self._map.nodes
        if len(nodes) == 0 or key in self._no_drive:
            return []
        dist = np.hypot(*(nodes - q[:2]).T)
        near = np.argsort(dist)
        near = near[dist[near] <= self.connect_radius]
        if components is not None:
            allowed = np.zeros(int(self._map.component.max()) + 1, dtype=bool)
            allowed[list(components)] = True
            near = near[allowed[self._map.component[near]]]
        near = near[: self.neighbours]
        spin = _SpinTable(q, self._headings, self.collides)
        # The common case first: drive forwards to one of the nearest few, turning the short way.
        links = self._attach_options(q, near[:4], to_node, ((False, 0),), limit, spin, {})
        if links:
            return links
        drives: dict[bool, np.ndarray] = {}
        for options in (((False, 0), (True, 0)), ((False, 1), (False, -1), (True, 1), (True, -1))):
            links = self._attach_options(q, near, to_node, options, limit, spin, drives)
            if links:
                return links
        if not any(d.any() for d in drives.values()):
            self._no_drive.add(key)
        return []

    def _attach_options(
        self,
        q: np.ndarray,
        near: np.ndarray,
        to_node: bool,
        options: tuple[tuple[bool, int], ...],
        limit: int,
        spin: _SpinTable,
        drives: dict[bool, np.ndarray],
    ) -> list[tuple[int, np.ndarray]]:
        """Links to the `near` nodes using the (drive backwards, turn direction) options, first free option each.
        `drives` caches, per direction, which straight drives between q and the nodes are free."""
        nodes = self._map.nodes
        away = np.arctan2(nodes[near, 1] - q[1], nodes[near, 0] - q[0])  # heading from q towards each node
        travel = away if to_node else wrap(away + math.pi)
        k = len(near)
        todo = sorted({b for b, _ in options} - set(drives))
        if todo:  # one batch for every direction still unknown
            origin = q[None, :2].repeat(k, 0) if to_node else nodes[near]
            start = np.vstack([np.column_stack([origin, wrap(travel + math.pi * b)]) for b in todo])
            delta = np.tile((nodes[near] - q[:2]) * (1.0 if to_node else -1.0), (len(todo), 1))
            free = self._legs_free(start, np.column_stack([delta, np.zeros(len(delta))])).reshape(len(todo), k)
            drives.update(zip(todo, free))
        if not any(drives[b].any() for b, _ in options):
            return []
        headings = np.stack([wrap(travel + math.pi) if b else travel for b, _ in options])  # (O, K)
        turns = np.stack([_turn_delta(q[2], h, d) if to_node else _turn_delta(h, q[2], d) for (_, d), h in zip(options, headings)])
        turn_ok = spin.arc_free(np.full(turns.shape, q[2]) if to_node else headings, turns)
        links: list[tuple[int, np.ndarray]] = []
        for col in range(k):
            for o, (backwards, d) in enumerate(options):
                if turn_ok[o, col] and drives[backwards][col]:
                    node, h = nodes[near[col]], float(headings[o, col])
                    if to_node:
                        turn = turn_in_place(q, h, d)
                        path = np.vstack([turn, [[node[0], node[1], turn[-1, 2]]]])
                    else:
                        path = np.vstack([[[node[0], node[1], h]], turn_in_place(np.array([q[0], q[1], h]), q[2], d)])
                    links.append((int(near[col]), path))
                    break
            if len(links) >= limit:
                break
        return links

    def _node_path(self, sources: dict[int, float], targets: dict[int, float]) -> list[int] | None:
        """Shortest node sequence from any source to any target (source/target costs added)."""
        adjacency = self._map.adjacency
        best = dict(sources)
        heap = [(c, i) for i, c in sources.items()]
        heapq.heapify(heap)
        parent: dict[int, int] = {}
        done: set[int] = set()
        found, found_cost = None, math.inf
        while heap:
            c, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if c >= found_cost:
                break
            if u in targets and c + targets[u] < found_cost:
                found, found_cost = u, c + targets[u]
            for w, d in adjacency[u].items():
                if c + d < best.get(w, math.inf):
                    best[w] = c + d
                    parent[w] = u
                    heapq.heappush(heap, (c + d, w))
        if found is None:
            return None
        seq = [found]
        while seq[-1] in parent and seq[-1] not in sources:
            seq.append(parent[seq[-1]])
        return seq[::-1]

    # ------------------------------------------------------------------------------------------ queries
    def plan(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray | None:
        """Waypoints from q1 to q2, or None when no path was found with the roadmap grown to its limit."""
        q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
        if bool(np.any(self.collides(np.vstack([q1, q2])))):
            return None
        direct = [turn_drive_turn(q1, q2, backwards=b) for b in (False, True)]
        for path, ok in zip(direct, self._paths_free(direct)):
            if ok:
                return path
        if len(self._map.nodes) == 0:
            self._grow()
        while True:
            found = self._plan_roadmap(q1, q2)
            if found is not None or not self._grow():
                return found

    def _plan_roadmap(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray | None:
        heads = {i: p for i, p in self._attach(q1, to_node=True)}
        tails = {i: p for i, p in self._attach(q2, to_node=False)}
        if not heads or not tails:
            return None
        seq = self._node_path({i: path_length(p) for i, p in heads.items()}, {i: path_length(p) for i, p in tails.items()})
        if seq is None:
            return None
        nodes = self._map.nodes
        parts = [heads[seq[0]]]
        for a, b in itertools.pairwise(seq):
            h = drive_heading(nodes[a], nodes[b], False)
            parts.append(np.array([[*nodes[a], parts[-1][-1, 2]], [*nodes[a], h], [*nodes[b], h]]))
        tail = tails[seq[-1]]
        parts.append(np.vstack([[[*nodes[seq[-1]], parts[-1][-1, 2]]], tail]))
        return _drop_repeats(np.vstack(parts))

    def reachable(self, q1: np.ndarray, q2: np.ndarray) -> bool:
        """Whether the roadmap links q1 and q2 (both attach to one component): a cheap test that never grows
        the roadmap past its first batch, so it may say no to a reachable configuration in a tight spot."""
        q1, q2 = np.asarray(q1, dtype=float), np.asarray(q2, dtype=float)
        if len(self._map.nodes) == 0:
            self._grow()
        key = tuple(np.round(q1, 9))
        comps = self._start_components.get(key)
        if comps is None:
            comps = {int(self._map.component[i]) for i, _ in self._attach(q1, limit=3, to_node=True)}
            self._start_components[key] = comps
        if not comps or bool(self.collides(q2[None])[0]):
            return False
        return bool(self._attach(q2, limit=1, to_node=False, components=comps))


class _SpinTable:
    """Which headings are free at one place (sampled every angle step), to check many turns there at once."""

    def __init__(self, q: np.ndarray, headings: np.ndarray, collides: CollisionFn):
        self.q, self.headings, self.collides = q, headings, collides
        self.step = float(headings[1] - headings[0])
        self.n = len(headings)
        self.cum: np.ndarray | None = None  # filled on first use

    def arc_free(self, start: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """bool: no sampled heading between start and start + delta (either sign) is blocked."""
        if self.cum is None:
            n, q = self.n, self.q
            blocked = self.collides(np.column_stack([np.full(n, q[0]), np.full(n, q[1]), self.headings]))
            self.cum = np.concatenate([[0], np.cumsum(np.tile(blocked, 3))])
        lo = np.mod(np.where(delta >= 0, start, start + delta), TWO_PI)
        i0 = np.ceil(lo / self.step - 1e-9).astype(int)
        i1 = np.floor((lo + np.abs(delta)) / self.step + 1e-9).astype(int)
        i1 = np.minimum(i1, 3 * self.n - 1)
        return (i1 < i0) | (self.cum[np.maximum(i1 + 1, i0)] - self.cum[i0] == 0)


def _drop_repeats(waypoints: np.ndarray) -> np.ndarray:
    keep = [0]
    for i in range(1, len(waypoints)):
        a, b = waypoints[keep[-1]], waypoints[i]
        if abs(a[0] - b[0]) > 1e-12 or abs(a[1] - b[1]) > 1e-12 or abs(b[2] - a[2]) > 1e-12:
            keep.append(i)
    return waypoints[keep]
