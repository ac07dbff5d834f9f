"""Packing(k): layout rules, the placement law's packing odds (DOMAINS.md), seeding, and solvable instances."""

import math

import numpy as np
import pytest

from llmtamp.domains.packing import make
from llmtamp.domains.pick_place.instance import streams_of
from llmtamp.domains.pick_place.scripted import plan_moves
from llmtamp.domains.pick_place.streams import placement_candidates
from llmtamp.errors import ConfigError
from llmtamp.geometry.shapes import box_box_overlap, obb_overlap


_streams = streams_of


@pytest.mark.parametrize("k,expected,tol", [(3, 0.157, 0.015), (4, 0.019, 0.006), (5, 0.001, 0.0008)])
def test_random_plate_placements_are_mutually_free_with_the_reference_odds(k, expected, tol):
    inst = make(k=k, seed=0)
    plate = inst.scene.surfaces["plate"].box
    size = inst.scene.blocks["b1"].size
    n = 40000
    x, y, yaw, fits = placement_candidates(size, plate, np.random.default_rng(k), n * k)
    assert fits.all()
    c = np.column_stack([x, y]).reshape(n, k, 2)
    yw = yaw.reshape(n, k)
    half = np.array(size[:2]) / 2
    hit = obb_overlap(c[:, :, None], half, yw[:, :, None], c[:, None, :], half, yw[:, None, :])
    hit &= ~np.eye(k, dtype=bool)
    p_free = float(np.mean(~hit.any(axis=(1, 2))))
    assert abs(p_free - expected) < tol


def test_sample_pose_stream_follows_the_placement_law():
    inst = make(k=3, seed=1)
    st = _streams(inst)
    plate = inst.scene.surfaces["plate"]
    poses = [next(st.sample_pose("b1", "plate"))[0] for _ in range(200)]
    for p in poses:
        assert st.checks.check_pose("b1", "plate", p).ok
        assert p.z == pytest.approx(plate.top + 0.05, abs=1e-3)
    yaws = np.array([p.yaw for p in poses])
    assert yaws.min() < -2.5 and yaws.max() > 2.5  # uniform over [-pi, pi)
    table = [next(st.sample_pose("b2", "table"))[0] for _ in range(100)]
    plate_box = inst.scene.surfaces["plate"].box
    assert not any(box_box_overlap(inst.scene.block_box("b2", p), plate_box) for p in table)


@pytest.mark.parametrize("k", [3, 5])
def test_initial_layout_keeps_clearance_and_repeats_per_seed(k):
    a, b, c = make(k=k, seed=3), make(k=k, seed=3), make(k=k, seed=4)
    scene = a.scene
    plate = scene.surfaces["plate"].box
    boxes = [scene.block_box(n, p) for n, p in scene.initial.items()]
    for i, box in enumerate(boxes):
        assert not box_box_overlap(box, plate, margin=0.05 - 1e-9)
        assert all(not box_box_overlap(box, other, margin=0.05 - 1e-9) for other in boxes[i + 1:])
        assert all(_streams(a).checks.support(n, "table", p).ok for n, p in scene.initial.items())
    key = lambda inst: [(p.x, p.y, p.yaw) for p in inst.scene.initial.values()]  # noqa: E731
    assert key(a) == key(b) and key(a) != key(c)
    assert len(scene.blocks) == k and a.name == f"packing-{k}"
    assert a.problem.goal == ("and", *[("On", f"b{i + 1}", "plate") for i in range(k)])


def test_bad_arguments_are_config_errors():
    with pytest.raises(ConfigError):
        make(k=0, seed=0)
    with pytest.raises(ConfigError):
        make(k=3, seed=0, algorithm="nope")
    with pytest.raises(ConfigError):
        make(k=60, seed=0)  # no room on the table


def test_a_sequential_packing_plan_is_ground_truth_valid():
    inst = make(k=3, seed=0)
    found = plan_moves(_streams(inst), [(b, "plate") for b in inst.scene.blocks])
    assert found is not None
    plan, cost = found
    assert inst.simulate(plan).valid, inst.simulate(plan).message
    assert len(plan) == 12 and math.isfinite(cost)
    poses = {args[1]: args[2] for name, args in plan if name == "place"}
    assert all(_streams(inst).checks.support(b, "plate", p).ok for b, p in poses.items())
