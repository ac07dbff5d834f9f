"""Overlap kernels against a dense point-membership reference, plus the z-interval and batch contracts."""

import math

import numpy as np
import pytest

from llmtamp.geometry.shapes import Box, BoxSet, Disc, Polygon, collide


def _inside_box(b: Box, pts: np.ndarray) -> np.ndarray:
    c, s = math.cos(b.yaw), math.sin(b.yaw)
    d = pts - (b.x, b.y)
    lx, ly = d @ (c, s), d @ (-s, c)
    return (np.abs(lx) < b.hx) & (np.abs(ly) < b.hy)


def _random_box(rng: np.random.Generator) -> Box:
    return Box(*rng.uniform(-1, 1, 2), rng.uniform(-math.pi, math.pi), *rng.uniform(0.05, 0.6, 2), 0.0, 1.0)


def test_box_overlap_matches_point_sampling():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-2.0, 2.0, (60000, 2))
    disagreements = 0
    for _ in range(150):
        a, b = _random_box(rng), _random_box(rng)
        sampled = bool(np.any(_inside_box(a, pts) & _inside_box(b, pts)))
        if sampled != collide(a, b):
            # Sampling can only miss tiny overlaps; it can never see an overlap SAT denies.
            assert not sampled
            disagreements += 1
    assert disagreements <= 3


def test_touching_is_not_collision_and_margin_inflates():
    a = Box.from_size(0, 0, 1, 1, 0, 1)
    b = Box.from_size(1, 0, 1, 1, 0, 1)
    assert not collide(a, b)
    assert collide(a, b, margin=1e-6)
    assert collide(a, b.moved(dx=-1e-6))


def test_z_interval_separates():
    a = Box.from_size(0, 0, 1, 1, 0.0, 0.5)
    assert not collide(a, Box.from_size(0, 0, 1, 1, 0.5, 1.0))  # resting on top
    assert collide(a, Box.from_size(0, 0, 1, 1, 0.49, 1.0))
    assert not collide(a, Disc(0, 0, 0.3, 0.6, 0.7))


def test_disc_against_rotated_box():
    b = Box.from_size(0, 0, 2, 0.2, 0, 1, yaw=math.pi / 4)
    assert collide(Disc(0.6, 0.6, 0.05, 0, 1), b)  # on the diagonal, inside
    assert not collide(Disc(0.6, -0.6, 0.3, 0, 1), b)
    corner = b.corners()[2]
    assert collide(Disc(corner[0] + 0.05, corner[1], 0.06, 0, 1), b)
    assert not collide(Disc(corner[0] + 0.05, corner[1] + 0.05, 0.06, 0, 1), b)


def test_polygon_matches_equivalent_box():
    rng = np.random.default_rng(1)
    for _ in range(200):
        a, b = _random_box(rng), _random_box(rng)
        poly = Polygon(a.corners(), a.z0, a.z1)
        assert collide(poly, b) == collide(a, b)
        assert collide(b, poly) == collide(a, b)
    tri = Polygon(np.array([[0, 0], [1, 0], [0, 1]]), 0, 1)
    assert collide(tri, Disc(0.2, 0.2, 0.01, 0, 1))
    assert not collide(tri, Disc(0.8, 0.8, 0.1, 0, 1))
    assert collide(tri, Polygon(np.array([[0.4, 0.4], [1, 1], [0.4, 1]]), 0, 1))
    assert not collide(tri, Polygon(np.array([[0.6, 0.6], [1, 1], [0.6, 1]]), 0, 1))


def test_batches_agree_with_scalar_tests():
    rng = np.random.default_rng(2)
    boxes = [_random_box(rng).moved(dz=rng.uniform(-0.8, 0.8)) for _ in range(40)]
    others = [_random_box(rng) for _ in range(30)]
    s, t = BoxSet.from_boxes(boxes), BoxSet.from_boxes(others)
    expected = np.array([[collide(a, b) for b in others] for a in boxes])
    assert np.array_equal(s.pairwise(t), expected)
    for j, b in enumerate(others):
        assert np.array_equal(s.hits(b), expected[:, j])
    disc = Disc(0.1, 0.2, 0.3, 0.0, 1.0)
    assert np.array_equal(s.hits(disc), [collide(disc, a) for a in boxes])
    poly = Polygon(np.array([[0, 0], [0.5, 0.1], [0.2, 0.6]]), 0.2, 0.4)
    assert np.array_equal(s.hits(poly), [collide(poly, a) for a in boxes])
    assert s.any_hit(boxes[0]) and not BoxSet.from_boxes([]).any_hit(boxes[0])


def test_boxset_transform_and_subset():
    s = BoxSet.from_boxes([Box.from_size(1, 0, 0.2, 0.1, 0, 1)], names=["a"])
    moved = s.transformed(1.0, 2.0, math.pi / 2, dz=0.5)
    b = moved[0]
    assert (b.x, b.y, b.z0) == pytest.approx((1.0, 3.0, 0.5))
    assert b.yaw == pytest.approx(math.pi / 2)
    both = BoxSet.concat(s, moved)
    assert len(both.subset(np.array([False, True]))) == 1 and both.names == ["a", "a"]
    with pytest.raises(ValueError):
        BoxSet(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.zeros((2, 2)), names=["x"])
    with pytest.raises(ValueError):
        Polygon(np.zeros((2, 2)), 0, 1)


def test_any_pairwise_prefilter_agrees_with_full_test():
    rng = np.random.default_rng(3)
    for _ in range(30):
        s = BoxSet.from_boxes([_random_box(rng).moved(dx=rng.uniform(-3, 3)) for _ in range(8)])
        t = BoxSet.from_boxes([_random_box(rng).moved(dx=rng.uniform(-3, 3), dz=rng.uniform(-1, 1)) for _ in range(5)])
        assert s.any_pairwise(t) == bool(np.any(s.pairwise(t)))
        b = s.bounds()
        assert np.all(s.near(b)) and b[0] <= b[3]


def test_any_hit_fast_paths_agree_with_the_vectorized_test():
    rng = np.random.default_rng(4)
    for n in (3, 12, 40):  # below and above the plain-float threshold
        s = BoxSet.from_boxes([_random_box(rng).moved(dz=rng.uniform(-1, 1)) for _ in range(n)])
        for _ in range(40):
            shape = _random_box(rng).moved(dx=rng.uniform(-1.5, 1.5), dz=rng.uniform(-1.2, 1.2))
            for margin in (0.0, 0.05):
                assert s.any_hit(shape, margin) == bool(np.any(s.hits(shape, margin)))
