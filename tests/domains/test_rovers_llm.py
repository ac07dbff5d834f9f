"""Rovers LLM sampler specs: the request names the target and where it is; answers get the sampler's checks."""

import math

import pytest

from llmtamp.domains.rovers import make
from llmtamp.domains.rovers.values import Conf, Ray
from llmtamp.records import SAMPLING_FAILURES


@pytest.fixture(scope="module")
def inst():
    return make(4, seed=3)


def _first(inst, stream, *inputs):
    it = inst.problem.stream_map[stream].make(*inputs)
    for _ in range(80):
        out = next(it)
        if out:
            return out[0]
    raise AssertionError("no sample")


def test_requests_name_the_target_and_its_position(inst):
    specs = inst.llm_samplers
    assert set(specs) == {"obj-inv-visible", "com-inv-visible"}
    o = inst.scene.objectives["o1"]
    text = specs["obj-inv-visible"].describe_request(("v0", "o1"))
    assert "o1" in text and f"{o.x:.3f}" in text and f"{o.y:.3f}" in text and "v0" in text
    lander = inst.scene.lander
    text = specs["com-inv-visible"].describe_request(("v1", "lander"))
    assert "lander" in text and f"{lander.x:.3f}" in text and "4.0" in text
    assert specs["obj-inv-visible"].answer_fields == ("x", "y", "theta")


def test_geometry_text_lists_every_body(inst):
    text = inst.geometry_text()
    for name in inst.scene.fixed.names + list(inst.scene.rocks):
        assert name in text
    assert "depth 2.0" in text and "range 4.0" in text


def test_a_sampled_answer_passes_and_broken_ones_fail_with_their_reason(inst):
    spec = inst.llm_samplers["obj-inv-visible"]
    sc = inst.scene
    target = next(o for o, m in sc.objective_mound.items() if sc.mounds[m].x > 1)  # right outer mound
    q, _ = _first(inst, "obj-inv-visible", "v0", target)
    answer = {"x": q.q[0], "y": q.q[1], "theta": q.q[2]}
    outputs = spec.make_value(("v0", target), answer)
    assert isinstance(outputs[0], Conf) and isinstance(outputs[1], Ray)
    assert spec.check(("v0", target), outputs).ok
    # theta omitted: the base faces the target.
    facing = spec.make_value(("v0", target), {"x": q.q[0], "y": q.q[1]})
    assert facing[0].q[2] == pytest.approx(math.atan2(sc.objectives[target].y - q.q[1], sc.objectives[target].x - q.q[0]))

    post = next(iter(sc.posts.values()))
    box = sc.objectives[target]
    cases = {
        "collision": {"x": post.x, "y": post.y},
        "out_of_bounds": {"x": 3.0, "y": 0.0},
        "out_of_range": {"x": box.x, "y": box.y - 2.3},
        "not_visible": {"x": box.x, "y": box.y - 1.0, "theta": 0.0},
    }
    for reason, ans in cases.items():
        res = spec.check(("v0", target), spec.make_value(("v0", target), ans))
        assert not res.ok and res.reason == reason and res.reason in SAMPLING_FAILURES, (reason, res)
    # Imaging the right outer objective from the left room: v1 cannot get there, v0 cannot see from there.
    res = spec.check(("v1", target), spec.make_value(("v1", target), {"x": box.x - 1.5, "y": box.y - 1.0}))
    assert not res.ok and res.reason in ("not_reachable", "not_visible", "out_of_range", "collision")
    assert spec.check(("v0", target), (outputs[0],)).reason == "format"


def test_unreachable_answer_is_reported(inst):
    spec = inst.llm_samplers["com-inv-visible"]
    q, _ = _first(inst, "com-inv-visible", "v1", "lander")  # a good spot in the left room
    answer = {"x": q.q[0], "y": q.q[1], "theta": q.q[2]}
    assert spec.check(("v1", "lander"), spec.make_value(("v1", "lander"), answer)).ok
    res = spec.check(("v0", "lander"), spec.make_value(("v0", "lander"), answer))
    assert not res.ok and res.reason == "not_reachable" and "v0" in res.message
