import math

import numpy as np

from llmtamp.geometry.rays import Pyramid, segments_hit_boxes, view_of_box
from llmtamp.geometry.shapes import Box, BoxSet

LOW_WALL = Box.from_size(0.0, 0.0, 0.1, 4.0, 0.0, 0.1)
POST = Box.from_size(0.0, 0.0, 0.1, 0.1, 0.0, 0.4)


def _set(*boxes):
    return BoxSet.from_boxes(boxes)


def test_horizontal_ray_passes_over_low_wall_but_not_through_post():
    p0, p1 = np.array([[-1.0, 0.0, 0.3]]), np.array([[1.0, 0.0, 0.3]])
    hits = segments_hit_boxes(p0, p1, _set(LOW_WALL, POST))
    assert hits.tolist() == [[False, True]]


def test_segment_hits_depend_on_height_band_and_extent():
    boxes = _set(POST)
    starts = np.array([[-1, 0, 0.3], [-1, 0, 0.5], [-1, 0.2, 0.3], [-1, 0, 0.3], [-1, -1, 0.3]], dtype=float)
    ends = np.array([[1, 0, 0.3], [1, 0, 0.5], [1, 0.2, 0.3], [-0.2, 0, 0.3], [1, 1, 0.3]], dtype=float)
    assert segments_hit_boxes(starts, ends, boxes)[:, 0].tolist() == [True, False, False, False, True]


def test_descending_segment_enters_band_only_near_its_end():
    # From 0.3 m down to 0.1 m just past the wall: it stays above the wall top while crossing it.
    assert not segments_hit_boxes(np.array([[-1.0, 0, 0.3]]), np.array([[0.2, 0, 0.1]]), _set(LOW_WALL))[0, 0]
    assert segments_hit_boxes(np.array([[-1.0, 0, 0.3]]), np.array([[0.2, 0, 0.0]]), _set(LOW_WALL))[0, 0]


def test_radius_thickens_the_ray():
    p0, p1 = np.array([[-1.0, 0.06, 0.3]]), np.array([[1.0, 0.06, 0.3]])
    assert not segments_hit_boxes(p0, p1, _set(POST))[0, 0]
    assert segments_hit_boxes(p0, p1, _set(POST), radius=0.02)[0, 0]


def test_rotated_box_is_hit_in_its_own_frame():
    diamond = Box(0.0, 0.0, math.pi / 4, 0.1, 0.1, 0.0, 0.4)
    # The diamond's corner reaches x = 0.1414 on the axis; a vertical ray at x=0.13 crosses it, at 0.15 misses.
    hit = segments_hit_boxes(np.array([[0.13, -1, 0.2], [0.15, -1, 0.2]]), np.array([[0.13, 1, 0.2], [0.15, 1, 0.2]]), _set(diamond))
    assert hit[:, 0].tolist() == [True, False]


def _cone(apex, near_x, half_w, z0, z1):
    base = np.array([[near_x, -half_w, z0], [near_x, half_w, z0], [near_x, half_w, z1], [near_x, -half_w, z1]])
    return Pyramid(np.asarray(apex, dtype=float), base)


def test_pyramid_over_low_wall_touches_only_tall_things():
    cone = _cone((-1.0, 0.0, 0.3), 1.0, 0.05, 0.1, 0.3)
    assert cone.hits(_set(LOW_WALL, POST)).tolist() == [False, True]


def test_pyramid_separated_and_corner_cases():
    cone = _cone((0.0, 0.0, 0.3), 2.0, 0.1, 0.2, 0.4)
    beside = Box.from_size(1.0, 0.3, 0.1, 0.1, 0.0, 0.4)  # the cone is 0.05 wide at x = 1
    inside = Box.from_size(1.0, 0.0, 0.02, 0.02, 0.0, 0.4)
    behind = Box.from_size(-0.5, 0.0, 0.1, 0.1, 0.0, 1.0)
    below = Box.from_size(1.0, 0.0, 0.1, 0.1, 0.0, 0.2)  # cone bottom at x = 1 is z 0.25
    assert cone.hits(_set(beside, inside, behind, below)).tolist() == [False, True, False, False]


def test_view_of_box_field_of_view_and_near_range():
    target = Box.from_size(1.5, 0.0, 0.07, 0.07, 0.1, 0.3)
    hfov, vfov = 0.785, 0.602
    ok = view_of_box(np.array([0.0, 0.0, 0.3]), 0.0, target, hfov, vfov, 2.0)
    assert ok.ok and ok.pyramid is not None and abs(ok.near_depth - 1.465) < 1e-9
    close = view_of_box(np.array([0.9, 0.0, 0.3]), 0.0, target, hfov, vfov, 2.0)  # bottom below the view
    assert not close.ok and close.reason == "outside_fov"
    aside = view_of_box(np.array([0.0, 0.0, 0.3]), 0.6, target, hfov, vfov, 2.0)
    assert not aside.ok and aside.reason == "outside_fov"
    far = view_of_box(np.array([-1.0, 0.0, 0.3]), 0.0, target, hfov, vfov, 2.0)
    assert not far.ok and far.reason == "too_far"
    behind = view_of_box(np.array([0.0, 0.0, 0.3]), math.pi, target, hfov, vfov, 2.0)
    assert not behind.ok and behind.reason == "behind" and behind.pyramid is None


def test_view_pyramid_ends_at_the_near_face():
    target = Box.from_size(1.5, 0.0, 0.1, 0.1, 0.1, 0.3)
    view = view_of_box(np.array([0.0, 0.0, 0.3]), 0.0, target, 0.785, 0.602, 2.0)
    assert np.allclose(view.pyramid.base[:, 0], 1.45)
    assert np.allclose(sorted(view.pyramid.base[:, 2]), [0.1, 0.1, 0.3, 0.3])
    # An obstacle just behind the near face (inside the target's extent) is not reached by the cone.
    assert not view.pyramid.hits(_set(Box.from_size(1.5, 0.0, 0.05, 0.05, 0.0, 0.4)))[0]
