"""SE(2) footprint planning: solvable queries succeed with free paths, impossible ones fail, seeds repeat."""

import math

import numpy as np

from llmtamp.geometry.motion import FootprintPlanner, interpolate_path, path_length
from llmtamp.geometry.shapes import Box, BoxSet

FOOT = BoxSet.from_boxes([Box.from_size(0, 0, 0.67, 0.67, 0.0, 1.5)])


def _wall_with_gap(gap: float) -> BoxSet:
    """A wall across x = 0 with a gap of `gap` around y = 1.5, plus a low kerb the footprint ignores."""
    lo = 1.5 - gap / 2
    hi = 1.5 + gap / 2
    return BoxSet.from_boxes(
        [
            Box.from_size(0, (-2.5 + lo) / 2, 0.2, lo + 2.5, 0, 1),
            Box.from_size(0, (hi + 2.5) / 2, 0.2, 2.5 - hi, 0, 1),
            Box.from_size(-1.0, 0, 0.1, 3.0, 1.6, 1.7),  # above the footprint's z-range
        ]
    )


def test_plans_through_a_gap_and_the_path_is_free():
    planner = FootprintPlanner(FOOT, _wall_with_gap(0.9), (-2.5, -2.5, 2.5, 2.5), np.random.default_rng(0))
    q1, q2 = np.array([-1.5, -1.5, 0.0]), np.array([1.5, -1.5, math.pi / 2])
    path = planner.plan(q1, q2)
    assert path is not None
    assert np.allclose(path[0], q1) and np.allclose(path[-1], q2)
    dense = interpolate_path(path, 0.01, 0.02)
    assert np.all(planner.free(dense))
    assert np.max(dense[:, 1]) > 1.0  # it had to go through the gap
    assert path_length(path) > 5.0
    # A second query reuses the roadmap and also succeeds.
    assert planner.plan(q2, np.array([-2.0, 2.0, 1.0])) is not None


def test_direct_edge_when_clear_and_none_when_impossible():
    planner = FootprintPlanner(FOOT, _wall_with_gap(0.9), (-2.5, -2.5, 2.5, 2.5), np.random.default_rng(1))
    path = planner.plan(np.array([-2.0, -2.0, 0.0]), np.array([-1.5, 1.0, 2.0]))
    assert path is not None and len(path) == 2
    closed = FootprintPlanner(FOOT, _wall_with_gap(0.3), (-2.5, -2.5, 2.5, 2.5), np.random.default_rng(1),
                              initial_nodes=100, max_nodes=400)
    assert closed.plan(np.array([-1.5, -1.5, 0.0]), np.array([1.5, -1.5, 0.0])) is None
    assert closed.plan(np.array([0.0, 0.0, 0.0]), np.array([1.5, -1.5, 0.0])) is None  # start in collision
    assert not closed.free(np.array([[3.0, 0.0, 0.0]]))[0]  # outside the limits


def test_same_seed_same_path():
    paths = []
    for _ in range(2):
        planner = FootprintPlanner(FOOT, _wall_with_gap(0.9), (-2.5, -2.5, 2.5, 2.5), np.random.default_rng(7))
        paths.append(planner.plan(np.array([-1.5, -1.5, 0.0]), np.array([1.5, -1.5, 0.0])))
    assert np.array_equal(paths[0], paths[1])


def test_single_conf_fast_path_agrees_with_the_batch_test():
    from llmtamp.geometry.motion import footprint_free

    obstacles = _wall_with_gap(0.9)
    confs = np.random.default_rng(3).uniform(-2.5, 2.5, (200, 3))
    batch = footprint_free(FOOT, obstacles, (-2.4, -2.4, 2.4, 2.4), confs)
    single = [footprint_free(FOOT, obstacles, (-2.4, -2.4, 2.4, 2.4), c)[0] for c in confs]
    assert np.array_equal(batch, single) and 0 < batch.sum() < len(confs)
