"""The simulator's slot order: farthest-first from the first slot, the same order a full rescan gives."""

import math
import random

from llmtamp.sim.geometry import _spread


def _rescan(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Farthest-first by rescanning every remaining point against every chosen one (the definition)."""
    order, rest = [points[0]], points[1:]
    while rest:
        best = max(rest, key=lambda p: min(math.hypot(p[0] - q[0], p[1] - q[1]) for q in order))
        order.append(best)
        rest.remove(best)
    return order


def test_spread_matches_the_definition_on_grids_and_random_points():
    rng = random.Random(3)
    grid = [(-1 + 2 * i / 14, -0.5 + j / 12) for i in range(15) for j in range(13)]  # many equal distances
    scattered = [(round(rng.uniform(0, 1), 1), round(rng.uniform(0, 1), 1)) for _ in range(120)]
    for points in (grid, scattered, [(0.0, 0.0)], [(0.0, 0.0), (1.0, 0.0), (0.5, 0.0)]):
        assert _spread(points) == _rescan(points)
    assert _spread([]) == []


def test_spread_puts_the_far_corner_second():
    points = [(0.0, 0.0), (0.1, 0.0), (1.0, 1.0), (0.5, 0.5)]
    assert _spread(points)[:2] == [(0.0, 0.0), (1.0, 1.0)]
