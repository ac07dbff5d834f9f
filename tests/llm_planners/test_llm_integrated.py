"""INTEGRATED: the LLM's values are checked, counted by reason, fed back, and bound to the plan's '#' objects."""

from __future__ import annotations

import json
import re

import pytest
from llm_responders import FdResponder

from llmtamp.domains import make_domain
from llmtamp.llm import ScriptedModel
from llmtamp.llm_planners.integrated import ProposalQueue, cost_text
from llmtamp.records import RunSpec
from llmtamp.runs import execute

PLATE = {  # three 7 cm blocks on the 27 cm plate, clear of each other and of the fingers
    ("sample-pose", ("b1", "plate")): (-0.07, -0.07, 0.0),
    ("sample-pose", ("b2", "plate")): (0.07, -0.07, 0.0),
    ("sample-pose", ("b3", "plate")): (0.0, 0.07, 0.0),
}


def _values_line(answer: str, name_part: str) -> str:
    return next(line for line in answer.splitlines() if line.startswith("(#") and name_part in line)


def _wrong_values(answer: str) -> str:
    """Block b1 off the plate, a value for a real object, and an unreadable line."""
    line = _values_line(answer, "b1 plate")
    bad = re.sub(r": \(.*\)$", ": (0.12 0.0 0.0)", line)
    return answer.replace(line, bad) + "\n(v1 b1 plate): (0 0 0)\nb2 goes in the middle"


def _no_values(answer: str) -> str:
    return answer.split("--Values--:")[0]


def _run(planner: str, domain: str, responder, time_limit: float = 60, tmp_path=None):
    spec = RunSpec(planner=planner, domain=domain, seed=0, time_limit_s=time_limit,
                   llm_model=ScriptedModel(responder),
                   artifacts_dir=str(tmp_path) if tmp_path else None)
    try:
        return execute(spec)
    finally:
        responder.close()


def test_values_are_checked_counted_fed_back_then_bound(tmp_path):
    base = "adaptive"
    responder = FdResponder(make_domain("packing-3", 0, base), fixed=PLATE, mangles=[_wrong_values, _no_values])
    record = _run(f"{base}-direct-integrated", "packing-3", responder, tmp_path=tmp_path)
    assert record.outcome == "solved", record.error
    c = record.counters
    assert c["sample_fail_not_stable"] == 1 and c["sample_fail_not_optimistic"] == 1
    assert c["sample_fail_format"] == 1 and c["sample_fail_no_samples"] == 1
    assert c["tokens_integrated_input"] > 0 and c["tokens_pddl_input"] == 0
    plan = json.loads(record.plan_json)
    places = [s for s in plan if s.startswith("(place")]
    # the engine bound the plan's poses to the proposed values (Pose repr: p(x,y,yaw))
    assert any("b1 p(-0.07,-0.07,0.00)" in s for s in places), places
    assert any("b3 p(0.00,0.07,0.00)" in s for s in places), places
    chats = sorted((tmp_path / "transcripts").glob("chat_*_integrated.json"))
    dialog = json.loads(chats[-1].read_text())
    feedback = [t["user"] for t in dialog["turns"][1:]]
    assert len(feedback) == 2
    assert "not stable" in feedback[0] and "v1" in feedback[0] and "b2 goes in the middle" in feedback[0]
    assert "no --Values--: section" in feedback[1]
    first = dialog["turns"][0]["user"]
    assert "Scene geometry:" in first and "plate: centre" in first and "#p" in first.split("Values not computed yet")[1]
    assert "Action costs" in dialog["system"] and "(distance ?q1 ?q2)" in dialog["system"]


@pytest.mark.slow
def test_rover_configurations_are_proposed_and_used(tmp_path):
    responder = FdResponder(make_domain("rovers-2", 0, "adaptive"))
    record = _run("adaptive-direct-integrated", "rovers-2", responder, time_limit=90, tmp_path=tmp_path)
    assert record.outcome == "solved", record.error
    first = json.loads(max((tmp_path / "transcripts").glob("chat_*.json")).read_text())["turns"][0]["user"]
    assert "obj-inv-visible(" in first and "(x y theta)" in first
    assert "Imaging range" in first  # the scene geometry
    assert "base path" not in first or "waypoints" in first  # trajectories summarised, never listed point by point


def test_proposal_queue_newest_first():
    q = ProposalQueue()
    q.put("s", ("a",), (1,))
    q.put("s", ("a",), (2,))
    assert len(q) == 2 and q.pop("s", ("a",)) == (2,) and q.pop("s", ("a",)) == (1,) and q.pop("s", ("a",)) is None


def test_cost_text_names_every_action():
    d = make_domain("packing-3", 0, "adaptive")
    from llmtamp.pddl.parser import parse_domain

    text = cost_text(parse_domain(d.problem.domain_pddl))
    assert "(move_base ?q1 ?q2 ?t): (distance ?q1 ?q2)" in text and "(pick ?a ?o ?p ?g ?q ?t): 1" in text
