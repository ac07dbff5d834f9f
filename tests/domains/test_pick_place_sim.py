"""The ground-truth simulator rejects broken plans and names the first violation; the LLM pose checks."""

import dataclasses

import numpy as np
import pytest

from llmtamp.domains import make_domain
from llmtamp.domains.pick_place import robot
from llmtamp.domains.pick_place.model import BaseConf, BaseTraj, Pose
from llmtamp.domains.pick_place.instance import streams_of
from llmtamp.domains.pick_place.scripted import plan_moves


_streams = streams_of


@pytest.fixture(scope="module")
def packed():
    inst = make_domain("packing-2", 0)
    plan, _ = plan_moves(_streams(inst), [("b1", "plate"), ("b2", "plate")])
    assert inst.simulate(plan).valid
    return inst, plan


def _replace(plan, i, name=None, **arg_index_values):
    step_name, args = plan[i]
    args = list(args)
    for idx, value in arg_index_values.items():
        args[int(idx[1:])] = value
    return plan[:i] + [(name or step_name, tuple(args))] + plan[i + 1:]


def test_truncated_plan_fails_the_goal(packed):
    inst, plan = packed
    result = inst.simulate(plan[:4])
    assert not result.valid and result.reason == "goal" and "b2" in result.message


def test_base_path_through_the_table_is_a_collision(packed):
    inst, plan = packed
    q0 = inst.scene.base_start
    far = BaseConf(1.0, 0.0, np.pi)
    through = BaseTraj(q0, far, np.array([q0.array, far.array]))
    result = inst.simulate([("move_base", (q0, far, through))] + plan)
    assert not result.valid and result.step == 0 and result.reason == "collision" and "table" in result.message
    outside = BaseConf(-3.0, 0.0, 0.0)
    result = inst.simulate([("move_base", (q0, outside, BaseTraj(q0, outside, np.array([q0.array, outside.array]))))])
    assert result.reason == "out_of_bounds"


def test_unreachable_pick_and_double_move(packed):
    inst, plan = packed
    st = _streams(inst)
    name, (a, body, pose, grasp, q, traj) = plan[1]
    far = BaseConf(-2.0, 0.0, 0.0)
    (motion,) = st.plan_base_motion(inst.scene.base_start, far)
    bad = [("move_base", (inst.scene.base_start, far, motion)),
           ("pick", (a, body, pose, grasp, far, robot.arm_trajectory(inst.scene.blocks[body], pose, grasp, far)))]
    result = inst.simulate(bad)
    assert not result.valid and result.step == 1 and result.reason == "not_reachable"
    twice = [plan[0], ("move_base", (plan[0][1][1], plan[0][1][1], plan[0][1][2]))]
    assert inst.simulate(twice).reason == "precondition"
    again = inst.simulate(plan[:2] + [plan[1]])
    assert again.reason == "precondition" and again.step == 2 and "already holds b1" in again.message


def test_placing_into_another_block_and_off_the_table(packed):
    inst, plan = packed
    b1_target = plan[3][1][2]
    _, (a, body, pose, grasp, q, traj) = plan[7]
    clash = Pose(body, b1_target.x + 0.02, b1_target.y, b1_target.z, b1_target.yaw, "plate")
    bad = plan[:7] + [("place", (a, body, clash, grasp, q, traj))]
    result = inst.simulate(bad)
    assert not result.valid and result.step == 7 and result.reason in ("collision", "invalid_action")
    # With a trajectory made for that pose, the failure is the block collision itself.
    rebuilt = robot.arm_trajectory(inst.scene.blocks[body], clash, grasp, q)
    result = inst.simulate(plan[:7] + [("place", (a, body, clash, grasp, q, rebuilt))])
    assert result.reason in ("collision", "not_reachable")
    if result.reason == "collision":
        assert "b1" in result.message
    hover = dataclasses.replace(pose, z=pose.z + 0.2)
    rebuilt = robot.arm_trajectory(inst.scene.blocks[body], hover, grasp, q)
    result = inst.simulate(plan[:7] + [("place", (a, body, hover, grasp, q, rebuilt))])
    assert result.reason == "not_stable"


def test_malformed_steps_are_classified(packed):
    inst, plan = packed
    assert inst.simulate([("fly", ())]).reason == "invalid_action"
    assert inst.simulate([("pick", ("left", "b1", "nonsense", None, None, None))]).reason == "invalid_action"
    assert inst.simulate(["garbage"]).reason == "invalid_action"
    _, (a, body, pose, grasp, q, traj) = plan[1]
    other_traj = plan[5][1][5]
    assert inst.simulate(_replace(plan, 1, a5=other_traj)).reason == "invalid_action"


def test_llm_pose_sampler_checks_name_the_failure():
    inst = make_domain("blocked", 0)
    spec = inst.llm_samplers["sample-pose"]
    assert spec.stream == "sample-pose" and spec.answer_fields == ("x", "y", "yaw")
    assert "table1" in spec.describe_request(("red", "table1"))
    check = lambda x, y, yaw=0.0: spec.check(("red", "table1"), spec.make_value(("red", "table1"),  # noqa: E731
                                                                                  {"x": x, "y": y, "yaw": yaw}))
    assert check(4.30, 0.50).ok
    assert check(4.65, 0.30).reason == "collision"  # inside wall1
    assert check(4.30, -0.30).reason == "collision"  # on the plate, which is not table1
    assert check(4.79, 0.50).reason == "not_stable"  # overhangs the edge
    assert check(3.00, 0.00).reason == "out_of_bounds"
    assert check(float("nan"), 0.0).reason == "format"
    (p,) = spec.make_value(("red", "plate"), {"x": 4.5, "y": -0.3, "yaw": 0.5})
    assert spec.check(("red", "plate"), (p,)).ok and p.surface == "plate"


def test_describe_value_and_geometry_text():
    inst = make_domain("blocked", 0)
    text = inst.geometry_text()
    for word in ("table1", "table2", "plate", "wall1", "wall2", "wall3", "green1", "red", "0.07 x 0.07 x 0.14"):
        assert word in text
    st = _streams(inst)
    p = inst.scene.initial["red"]
    g = robot.grasps_for(inst.scene.blocks["red"], "side")[0]
    q, traj = next(o for o in st.inverse_kinematics("left", "red", p, g) if o is not None)
    (bt,) = st.plan_base_motion(inst.scene.base_start, q)
    assert "red at x=4.350" in inst.describe_value(p)
    assert "side grasp of red" in inst.describe_value(g)
    assert "base at" in inst.describe_value(q)
    assert "carry -> approach -> grasp" in inst.describe_value(traj) and "wp" not in inst.describe_value(traj)
    assert "waypoints" in inst.describe_value(bt)
    assert repr(p) == "p(4.35,0.30,0.00)" and repr(q).startswith("q(")


def test_pictures_are_written(packed, tmp_path):
    from PIL import Image

    inst, plan = packed
    png = inst.render(tmp_path / "scene.png")
    with_plan = inst.render(tmp_path / "plan.png", plan)
    gif = inst.render_gif(tmp_path / "plan.gif", plan)
    assert Image.open(png).size[0] == Image.open(with_plan).size[0] == 1000
    assert Image.open(gif).n_frames > len(plan)
