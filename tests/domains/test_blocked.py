"""Blocked's defining facts (DOMAINS.md): green1 is walled in behind red; clearing red is cheap; the detour ~60."""

import itertools

import pytest

from llmtamp.domains.blocked import make
from llmtamp.domains.pick_place import robot
from llmtamp.domains.pick_place.model import Pose
from llmtamp.domains.pick_place.instance import streams_of
from llmtamp.domains.pick_place.scripted import plan_moves


_streams = streams_of


@pytest.fixture(scope="module")
def blocked():
    return make(k=1, seed=0)


def test_every_side_grasp_of_green1_is_blocked_while_red_is_in_place(blocked):
    st, scene = _streams(blocked), blocked.scene
    p1, p_red = scene.initial["green1"], scene.initial["red"]
    grasps = robot.grasps_for(scene.blocks["green1"], "side")
    assert len(grasps) == 4
    open_after_red = []
    for g in grasps:
        walls = st.checks.fixed_hits(st.checks.approach_sweep(p1, g), "table1")
        blocked_by_red = not st.cfree_approach_pose("green1", p1, g, "red", p_red)
        assert walls or blocked_by_red, f"{g} reaches green1 with red in place"
        if walls:  # dead for good: the IK stream ends at once
            assert list(itertools.islice(st.inverse_kinematics("left", "green1", p1, g), 3)) == []
        else:
            open_after_red.append(g)
    # Once red stands elsewhere (here: on table2) the walls leave exactly the -x approach open.
    assert [g.label for g in open_after_red] == ["-x"]
    far = Pose("red", -4.5, 0.3, p_red.z, 0.0, "table2")
    assert st.cfree_approach_pose("green1", p1, open_after_red[0], "red", far)


def test_clearing_red_is_cheap_and_the_far_detour_costs_about_60():
    detours, clears = [], []
    for seed in range(3):
        inst = make(k=1, seed=seed)
        detour = plan_moves(_streams(inst), [("green2", "plate")])
        clear = plan_moves(_streams(inst), [("red", "table1"), ("green1", "plate")], tries=100)
        assert detour is not None and clear is not None
        for plan, _ in (detour, clear):
            assert inst.simulate(plan).valid, inst.simulate(plan).message
        assert [a for a, _ in clear[0]].count("pick") == 2 and clear[0][3][1][1] == "red"
        detours.append(detour[1])
        clears.append(clear[1])
    assert 52 <= sum(detours) / 3 <= 75
    assert max(clears) < min(detours) / 1.5


def test_direct_pick_of_green1_is_rejected_by_the_simulator(blocked):
    st, scene = _streams(blocked), blocked.scene
    p1 = scene.initial["green1"]
    g = next(g for g in robot.grasps_for(scene.blocks["green1"], "side") if g.label == "-x")
    q, traj = next(out for out in st.inverse_kinematics("left", "green1", p1, g) if out is not None)
    (motion,) = st.plan_base_motion(scene.base_start, q)
    plan = [("move_base", (scene.base_start, q, motion)), ("pick", ("left", "green1", p1, g, q, traj))]
    result = blocked.simulate(plan)
    assert not result.valid and result.step == 1 and result.reason == "collision"
    assert "red" in result.message


def test_same_seed_same_layout_and_samples():
    a, b, c = make(k=2, seed=5), make(k=2, seed=5), make(k=2, seed=6)
    xy = lambda inst: [(p.x, p.y, p.yaw) for p in inst.scene.initial.values()]  # noqa: E731
    assert xy(a) == xy(b) and xy(a) != xy(c)
    assert set(a.scene.blocks) == {"green1", "red", "green2", "green3"}
    first = lambda inst: next(_streams(inst).sample_pose("red", "table2"))[0]  # noqa: E731
    pa, pb = first(a), first(b)
    assert (pa.x, pa.y, pa.yaw) == (pb.x, pb.y, pb.yaw)
    assert a.name == "blocked-2" and make(k=1, seed=0).name == "blocked"
