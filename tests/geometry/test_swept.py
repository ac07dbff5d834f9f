"""Swept volumes: interpolation bounds, vectorized sweeps equal per-frame placement, staircase links."""

import math

import numpy as np
import pytest

from llmtamp.geometry.shapes import Box, BoxSet, collide
from llmtamp.geometry.swept import compose, interpolate, link, place, sweep


def test_interpolate_respects_steps_and_short_yaw():
    frames = interpolate(np.array([[0, 0, 0, 3.0], [0.1, 0, 0.05, -3.0]]), step=0.01, yaw_step=0.05)
    assert np.allclose(frames[0], [0, 0, 0, 3.0]) and np.allclose(frames[-1, :3], [0.1, 0, 0.05])
    assert np.max(np.linalg.norm(np.diff(frames[:, :3], axis=0), axis=1)) <= 0.01 + 1e-12
    assert np.max(np.abs(np.diff(np.unwrap(frames[:, 3])))) <= 0.05 + 1e-12
    assert abs(np.unwrap(frames[:, 3])[-1] - 3.0) < 0.3  # went the short way across +-pi


def test_sweep_equals_placing_at_each_frame():
    local = BoxSet.from_boxes([Box.from_size(0.1, 0.0, 0.02, 0.1, 0.0, 0.05), Box.from_size(-0.1, 0.02, 0.05, 0.05, 0, 0.1)])
    frames = np.array([[1.0, 2.0, 0.5, 0.3], [0.0, -1.0, 0.1, -2.0]])
    swept = sweep(local, frames)
    for f in range(2):
        one = place(local, tuple(frames[f]))
        for i in range(2):
            a, b = swept[2 * f + i], one[i]
            assert (a.x, a.y, a.yaw, a.z0, a.z1) == pytest.approx((b.x, b.y, b.yaw, b.z0, b.z1))
    x, y, z, yaw = compose((1.0, 0.0, 0.2, math.pi / 2), (0.5, 0.0, 0.1, 0.0))
    assert (x, y, z, yaw) == pytest.approx((1.0, 0.5, 0.3, math.pi / 2))


def test_swept_gripper_cannot_tunnel_through_a_thin_wall():
    finger = BoxSet.from_boxes([Box.from_size(0, 0, 0.02, 0.02, 0, 0.02)])
    wall = Box.from_size(0.5, 0, 0.005, 1.0, 0, 1)
    path = interpolate(np.array([[0, 0, 0.1, 0], [1, 0, 0.1, 0]]), step=0.01)
    assert sweep(finger, path).any_hit(wall)
    assert not sweep(finger, path[:40]).any_hit(wall)


def test_link_is_a_staircase_following_the_segment():
    boxes = link(np.array([0, 0, 1.0]), np.array([1.0, 0, 0.6]), width=0.08, pieces=4)
    assert len(boxes) == 4
    assert boxes.zs[0, 1] == pytest.approx(1.04) and boxes.zs[-1, 0] == pytest.approx(0.56)
    assert np.all(np.diff(boxes.zs[:, 0]) < 0)
    # A low block under the high end is missed, the same block under the low end is hit.
    assert not boxes.any_hit(Box.from_size(0.1, 0, 0.05, 0.05, 0.7, 0.8))
    assert boxes.any_hit(Box.from_size(0.95, 0, 0.05, 0.05, 0.55, 0.65))
    assert collide(boxes[0], Box.from_size(0.0, 0.0, 0.01, 0.01, 0.99, 1.01))


def test_vectorized_links_equal_single_links_and_lift_is_exact():
    from llmtamp.geometry.swept import lift

    a = np.array([0.0, 0.0, 1.0])
    b = np.array([[1.0, 0.0, 0.6], [0.0, 1.0, 1.2]])
    both = link(a, b, width=0.08, pieces=3)
    for m in range(2):
        one = link(a, b[m], width=0.08, pieces=3)
        assert np.allclose(both.centers[3 * m:3 * m + 3], one.centers)
        assert np.allclose(both.zs[3 * m:3 * m + 3], one.zs)
        assert np.allclose(both.yaws[3 * m:3 * m + 3], one.yaws)
    local = BoxSet.from_boxes([Box.from_size(0.1, 0, 0.02, 0.02, 0, 0.05)])
    lifted = lift(local, (1.0, 0.0, 0.5, math.pi / 2), 0.13)
    dense = sweep(local, interpolate(np.array([[1.0, 0, 0.5, math.pi / 2], [1.0, 0, 0.63, math.pi / 2]]), step=0.001))
    assert lifted.zs[0] == pytest.approx([dense.zs[:, 0].min(), dense.zs[:, 1].max()])
    assert (lifted[0].x, lifted[0].y) == pytest.approx((1.0, 0.1))
