"""Every PDDL, POSES, PDDL+POSES and INTEGRATED planner solves through runs.execute with a prompt-reading scripted
model; counters, tokens, modes and transcripts reach the run record; bad set-ups are classified errors."""

from __future__ import annotations

import json

import pytest
from llm_responders import FdResponder

from llmtamp.domains import make_domain
from llmtamp.identity import PlannerId
from llmtamp.llm import ScriptedModel
from llmtamp.records import RunSpec
from llmtamp.runs import execute

BASES = ("adaptive", "bilevel")
COMPONENTS = ("pddl", "poses", "pddl+poses", "integrated")


def run(planner: str, domain: str, tmp_path, responder=None, time_limit: float = 60, **spec):
    pid = PlannerId.parse(planner)
    responder = responder or FdResponder(make_domain(domain, 0, pid.base))
    try:
        return execute(RunSpec(planner=planner, domain=domain, seed=0, time_limit_s=time_limit,
                               llm_model=ScriptedModel(responder), artifacts_dir=str(tmp_path), **spec))
    finally:
        responder.close()


def _cases():
    for base in BASES:
        for mode in ("direct", "thinking"):
            for comp in COMPONENTS:
                marks = [pytest.mark.slow] if mode == "thinking" else []
                yield pytest.param(f"{base}-{mode}-{comp}", "packing-3", marks=marks)
    for planner in ("adaptive-direct-pddl", "bilevel-direct-pddl", "adaptive-direct-integrated", "bilevel-direct-integrated"):
        yield pytest.param(planner, "blocked", marks=[pytest.mark.slow])
    yield pytest.param("adaptive-direct-pddl", "rovers-2", marks=[pytest.mark.slow])


@pytest.mark.parametrize("planner,domain", list(_cases()))
def test_planner_solves(planner, domain, tmp_path):
    record = run(planner, domain, tmp_path)
    assert record.outcome == "solved", record.error
    pid = PlannerId.parse(planner)
    roles = {"pddl": ["pddl"], "poses": ["sampling"], "pddl+poses": ["pddl", "sampling"], "integrated": ["integrated"]}[pid.llm]
    assert record.llm_calls > 0 and record.llm_time_s >= 0
    assert (record.counters["tokens_pddl_input"] > 0) == ("pddl" in roles)
    chats = [json.loads(p.read_text()) for p in sorted((tmp_path / "transcripts").glob("chat_*.json"))]
    assert chats and {c["role"] for c in chats} <= set(roles) and all(c["mode"] == pid.mode for c in chats)
    if "poses" in pid.llm:
        assert record.counters["tokens_sampling_input"] > 0  # the placements came from the sampler chat


def test_wrong_answers_are_repaired_and_counted(tmp_path):
    def invalid(answer):
        return answer.replace("--Plan--:", "--Plan--:\n1. (jump left b1)")

    def precondition(answer):  # drop the first base move: the first pick then lacks (atbconf ...)
        lines = answer.splitlines()
        i = lines.index("--Plan--:")
        return "\n".join(lines[: i + 1] + lines[i + 2:])

    def short(answer):  # only the first three actions: the goal literals stay unsatisfied
        lines = answer.splitlines()
        i = lines.index("--Plan--:")
        return "\n".join(lines[: i + 4])

    responder = FdResponder(make_domain("packing-3", 0, "adaptive"), mangles=[invalid, precondition, short])
    record = run("adaptive-direct-pddl", "packing-3", tmp_path, responder)
    assert record.outcome == "solved", record.error
    c = record.counters
    assert (c["pddl_fail_invalid_action"], c["pddl_fail_precondition"], c["pddl_fail_goal"]) == (1, 1, 1)
    assert c["pddl_fail_no_plan"] == 0  # levels without a reachable action instance are never asked
    chats = [json.loads(p.read_text()) for p in sorted((tmp_path / "transcripts").glob("chat_*.json"))]
    repaired = [c for c in chats if len(c["turns"]) >= 4]  # the planning call whose answers were mangled
    assert len(repaired) == 1
    feedback = [t["user"] for t in repaired[0]["turns"][1:]]
    assert "(jump left b1)" in feedback[0] and "(atbconf" in feedback[1] and "(on b" in feedback[2]


def test_scripted_file_model_and_no_plan_answers(tmp_path):
    script = tmp_path / "answers.json"
    script.write_text(json.dumps({"pddl": ["I cannot find a plan."] * 40}))
    record = execute(RunSpec(planner="bilevel-direct-pddl", domain="packing-3", seed=0, time_limit_s=30,
                             model=f"scripted:{script}", artifacts_dir=str(tmp_path / "art")))
    assert record.outcome in ("gave_up", "timeout"), record.error
    assert record.counters["pddl_fail_no_plan"] == record.llm_calls > 0
    assert list((tmp_path / "art" / "transcripts").glob("chat_*_pddl.txt"))


def test_missing_model_is_a_classified_error(tmp_path):
    record = execute(RunSpec(planner="adaptive-direct-pddl", domain="packing-3", seed=0, time_limit_s=10))
    assert record.outcome == "error" and "ConfigError" in record.error and "--model" in record.error


def test_exhausted_script_is_a_provider_error(tmp_path):
    script = tmp_path / "answers.json"
    script.write_text(json.dumps(["--Plan--:\n(fly b1)"]))  # needs a repair answer
    record = execute(RunSpec(planner="adaptive-direct-integrated", domain="packing-3", seed=0, time_limit_s=30,
                             model=f"scripted:{script}"))
    assert record.outcome == "error" and "script_exhausted" in record.error
