import math

import numpy as np

from llmtamp.geometry.shapes import Box, BoxSet, disc_obb_overlap, obb_overlap
from llmtamp.geometry.turn_drive_turn import TurnDriveTurnPlanner, densify, turn_drive_turn, turn_in_place, wrap

RADIUS = 0.15


def _disc_robot(boxes: BoxSet, limit: float = 2.0):
    def collides(confs):
        confs = np.atleast_2d(confs)
        out = np.any(np.abs(confs[:, :2]) > limit - RADIUS, axis=1)
        hit = disc_obb_overlap(confs[:, None, :2], RADIUS, boxes.centers[None], boxes.halves[None], boxes.yaws[None])
        return out | hit.any(axis=1)

    return collides


def _bar_robot(boxes: BoxSet, limit: float = 2.0):
    """A 0.5 x 0.1 bar: its heading matters, so turning in narrow places is not free."""

    def collides(confs):
        confs = np.atleast_2d(confs)
        out = np.any(np.abs(confs[:, :2]) > limit - 0.25, axis=1)
        hit = obb_overlap(confs[:, None, :2], np.array([0.25, 0.05]), confs[:, None, 2], boxes.centers[None], boxes.halves[None], boxes.yaws[None])
        return out | hit.any(axis=1)

    return collides


def _legs_are_pure(waypoints):
    d = np.diff(waypoints, axis=0)
    return np.all((np.hypot(d[:, 0], d[:, 1]) < 1e-9) | (np.abs(wrap(d[:, 2])) < 1e-9))


def test_densify_respects_steps_and_keeps_endpoints():
    w = turn_drive_turn(np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, math.pi / 2]))
    dense = densify(w, 0.05, 0.05)
    assert np.allclose(dense[0], w[0]) and np.allclose(dense[-1, :2], w[-1, :2])
    steps = np.diff(dense, axis=0)
    assert np.all(np.hypot(steps[:, 0], steps[:, 1]) <= 0.05 + 1e-9)
    assert np.all(np.abs(wrap(steps[:, 2])) <= 0.05 + 1e-9)
    assert _legs_are_pure(w)


def test_turn_in_place_directions():
    q = np.array([0.0, 0.0, 0.0])
    short = turn_in_place(q, 0.5)
    ccw = turn_in_place(q, -0.5, direction=1)
    cw = turn_in_place(q, 0.5, direction=-1)
    assert np.isclose(short[-1, 2], 0.5)
    assert np.isclose(ccw[-1, 2], 2 * math.pi - 0.5) and len(ccw) == 3
    dense = densify(ccw, 0.05, 0.05)
    assert np.all(wrap(np.diff(dense[:, 2])) > 0)  # really counter-clockwise all the way
    assert np.isclose(wrap(cw[-1, 2] - 0.5), 0.0) and np.all(wrap(np.diff(densify(cw, 1, 0.05)[:, 2])) < 0)


def test_planner_goes_around_a_wall_with_a_gap():
    wall = BoxSet.from_boxes([Box.from_size(0.0, -0.5, 0.1, 3.0, 0.0, 1.0)])  # gap for y > 1.0
    collides = _disc_robot(wall)
    planner = TurnDriveTurnPlanner(collides, (-1.9, 1.9, -1.9, 1.9), np.random.default_rng(0))
    q1, q2 = np.array([-1.0, -1.0, 0.0]), np.array([1.0, -1.0, math.pi])
    path = planner.plan(q1, q2)
    assert path is not None and _legs_are_pure(path)
    assert np.allclose(path[0], q1) and np.allclose(path[-1, :2], q2[:2]) and np.isclose(wrap(path[-1, 2] - q2[2]), 0)
    assert not collides(densify(path, 0.01, 0.01)).any()
    assert planner.reachable(q1, q2)


def test_planner_reports_separate_regions():
    wall = BoxSet.from_boxes([Box.from_size(0.0, 0.0, 0.1, 4.0, 0.0, 1.0)])
    planner = TurnDriveTurnPlanner(_disc_robot(wall), (-1.9, 1.9, -1.9, 1.9), np.random.default_rng(1), max_nodes=400)
    q1, q2 = np.array([-1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    assert not planner.reachable(q1, q2)
    assert planner.plan(q1, q2) is None
    assert planner.reachable(q1, np.array([-1.0, 1.5, 2.0]))


def test_planner_turns_only_where_there_is_room():
    # A corridor 0.3 wide: the bar cannot turn inside it, so it must enter and leave straight, turning outside.
    corridor = BoxSet.from_boxes(
        [Box.from_size(0.0, 0.3, 1.6, 0.3, 0.0, 1.0), Box.from_size(0.0, -0.3, 1.6, 0.3, 0.0, 1.0)]
    )
    collides = _bar_robot(corridor)
    planner = TurnDriveTurnPlanner(collides, (-1.7, 1.7, -1.7, 1.7), np.random.default_rng(2))
    q1, q2 = np.array([-1.3, 0.0, math.pi / 2]), np.array([1.3, 0.0, math.pi / 2])
    path = planner.plan(q1, q2)
    assert path is not None and not collides(densify(path, 0.01, 0.01)).any()


def test_planner_is_reproducible_with_its_seed():
    wall = BoxSet.from_boxes([Box.from_size(0.0, -0.5, 0.1, 3.0, 0.0, 1.0)])
    paths = []
    for _ in range(2):
        planner = TurnDriveTurnPlanner(_disc_robot(wall), (-1.9, 1.9, -1.9, 1.9), np.random.default_rng(5))
        paths.append(planner.plan(np.array([-1.0, -1.0, 0.0]), np.array([1.0, -1.0, 0.0])))
    assert np.array_equal(paths[0], paths[1])
