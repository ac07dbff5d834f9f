"""The switches that make the `paper` profile answer, read and report as the reference did (issue 22), each in
both positions: INTEGRATED answers without values, POSES' consumed-values feedback and drafts, BILEVEL's
repeated refinement failure, the reference's Rovers sampler (docs/PROTOCOL.md)."""

from __future__ import annotations

import json

import pytest
from test_protocol_switches import REFUSAL, _sampler, fd, run


def run_unique(*args, **overrides):
    """A run on unique optimistic objects, for the dynamics that need BILEVEL's first skeleton on blocked to fail
    to bind: on paper's shared objects the refined plan binds at once, so no refinement failure is fed back."""
    return run(*args, **{"engine.optimistic_objects": "unique", **overrides})


def _omit_values(answer: str) -> str:
    return answer.split("--Poses--:")[0].split("--Values--:")[0]


def _one_value_line(answer: str) -> str:
    head, sep, values = answer.partition("--Poses--:")
    return head + sep + "\n" + values.strip().splitlines()[0] if sep else answer


# --- protocol.unlisted_values --------------------------------------------------------------------------------------
@pytest.mark.parametrize("domain", ["packing-3", "blocked"])
def test_an_integrated_answer_without_values_is_bound_by_the_engineered_sampler_under_paper(domain):
    paper = run("adaptive-direct-integrated", domain, fd(domain, mangles=[_omit_values] * 1000))
    assert paper.outcome == "solved", paper.error
    assert paper.counters["llm_integrated_values_engineered"] >= 1 and paper.counters["llm_integrated_values_used"] == 0
    assert paper.counters["sample_fail_no_samples"] == paper.llm_calls  # the reference's num_no_samples_returned
    rejected = run("adaptive-direct-integrated", domain, fd(domain, mangles=[_omit_values] * 1000), time_limit=5,
                   **{"protocol.unlisted_values": "reject"})
    assert rejected.outcome != "solved" and rejected.counters["llm_integrated_values_engineered"] == 0
    assert rejected.counters["sample_fail_no_samples"] >= 2  # every answer sent back for its values


def test_a_one_line_poses_section_is_skipped_as_the_reference_reader_did():
    record = run("adaptive-direct-integrated", "packing-3", fd("packing-3", reference=True, mangles=[_one_value_line] * 1000))
    assert record.outcome == "solved", record.error
    assert record.counters["llm_integrated_values_used"] == 0 and record.counters["llm_integrated_values_engineered"] >= 3


# --- protocol.sampler_successes --------------------------------------------------------------------------------------
def _requests(tmp_path, role):
    out = []
    for path in sorted((tmp_path / "transcripts").glob("chat_*.json")):
        chat = json.loads(path.read_text())
        if chat["role"] == role:
            out += [t["user"] for t in chat["turns"]]
    return out


def test_poses_requests_list_the_consumed_placements_under_paper(tmp_path):
    record = run("adaptive-direct-poses", "packing-3", fd("packing-3"), tmp_path=tmp_path)
    assert record.outcome == "solved", record.error
    requests = _requests(tmp_path, "sampling")
    assert len(requests) >= 3 and not any("accepted locally" in r for r in requests)
    used = [r.split("Values the planner has used so far (input: value):\n")[1].split("\n\n")[0] for r in requests[1:]]
    counts = [sum(1 for line in u.splitlines() if line.startswith("- ")) for u in used]
    assert counts == sorted(counts) and counts[-1] >= len(requests) - 1  # a running list, one or more per request
    own = tmp_path / "own"
    record = run("adaptive-direct-poses", "packing-3", fd("packing-3"), tmp_path=own,
                 **{"protocol.sampler_successes": "candidates"})
    assert record.outcome == "solved", record.error
    requests = _requests(own, "sampling")
    assert any("accepted locally" in r for r in requests) and not any("used so far" in r for r in requests)


# --- protocol.sampler_drafts -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("drafts,read", [("all", 2), ("last", 1)])
def test_every_placements_block_is_read_under_paper(drafts, read):
    answer = "Draft:\nPlacements:\n(0, 0.0, 0.0, 0.0)\nOn reflection:\nPlacements:\n(0, 0.0, 0.01, 0.0)"
    sampler, _, _ = _sampler("packing-3", "sample-pose", "paper", [answer], **{"protocol.sampler_drafts": drafts})
    verdict = sampler.evaluate(("b1", "plate"), answer)
    assert len(verdict.outputs) == read


# --- protocol.repeat_refinement_failure -------------------------------------------------------------------------------
class RefuseSecondChat:
    """Answers as `inner`, except that the second PDDL chat's first answer is a refusal (a chat with no plan)."""

    def __init__(self, inner):
        self.inner, self.chats = inner, 0

    def __call__(self, role, system, messages):
        if role == "pddl" and sum(m["role"] == "user" for m in messages) == 1:
            self.chats += 1
            if self.chats == 2:
                return REFUSAL
        return self.inner(role, system, messages)

    def close(self):
        self.inner.close()


def _chat_openings(tmp_path) -> list[bool]:
    out = []
    for path in sorted((tmp_path / "transcripts").glob("chat_*.json"), key=lambda p: int(p.stem.split("_")[1])):
        chat = json.loads(path.read_text())
        if chat["role"] == "pddl":
            out.append("could not be refined" in chat["turns"][0]["user"])
    return out


@pytest.mark.parametrize("repeat,openings", [(True, [False, True, True]), (False, [False, True, False])])
def test_bilevel_repeats_the_last_refinement_failure_in_every_later_chat_under_paper(tmp_path, repeat, openings):
    record = run_unique("bilevel-direct-pddl", "blocked", RefuseSecondChat(fd("blocked", "bilevel")), tmp_path=tmp_path,
                        **{"protocol.repeat_refinement_failure": repeat, "protocol.llm_failure": "raise_limit"})
    assert record.outcome == "solved", record.error
    assert _chat_openings(tmp_path) == openings
    assert record.counters["llm_backtracking_feedback"] == sum(openings)  # once per chat opened with it


def test_integrated_is_told_it_may_choose_other_values_after_a_refinement_failure(tmp_path):
    record = run_unique("bilevel-direct-integrated", "blocked", fd("blocked", "bilevel"), tmp_path=tmp_path)
    assert record.outcome == "solved", record.error
    told = [p for p in _requests(tmp_path, "integrated") if "could not be refined" in p]
    assert told and all("choose other '#' objects" in p for p in told)


# --- protocol.sight_facts and protocol.sight_requests ------------------------------------------------------------------
def _rover_sampler(stream, answers, **overrides):
    from llmtamp.domains import make_domain

    inst = make_domain("rovers-2", 0, "adaptive")
    rover = sorted(inst.scene.starts)[0]
    target = "lander" if stream == "com-inv-visible" else sorted(inst.scene.objectives)[0]
    sampler, model, counters = _sampler("rovers-2", stream, "paper", answers, **overrides)
    return sampler, model, (rover, target)


def test_the_paper_rover_sampler_never_sees_its_target_and_asks_once_per_instance():
    sampler, model, inputs = _rover_sampler("com-inv-visible", ["Positions:\n(9.0 9.0)"] * 3)
    values = list(sampler.generate(*inputs))  # the generator ends by itself
    chat = model.chats[0]
    assert len(chat.turns) == 1 and all(v is None for v in values)
    assert "Target point: {target_point}" in chat.turns[0]["user"] and inputs[0] not in chat.turns[0]["user"]
    assert "  0: ((" in chat.system and "wall" not in chat.system.lower()  # obstacles by index, unnamed


def test_our_rover_sampler_names_its_target_and_keeps_asking():
    sampler, model, inputs = _rover_sampler("com-inv-visible", ["Positions:\n(9.0 9.0)"] * 3,
                                            **{"protocol.sight_facts": "named", "protocol.sight_requests": 0})
    gen = sampler.generate(*inputs)
    for _ in range(3):
        assert next(gen) is None
    chat = model.chats[0]
    assert len(chat.turns) == 3 and "{target_point}" not in chat.turns[0]["user"]
    assert "Target point: (" in chat.turns[0]["user"]


# --- protocol.prompt_hints and protocol.answer_format in INTEGRATED's problem prompt -----------------------------------
@pytest.mark.parametrize("profile", ["paper", "llmtamp"])
def test_integrated_prompt_carries_no_geometry_hints_and_lists_the_asked_fields_under_paper(tmp_path, profile):
    record = run("adaptive-direct-integrated", "packing-3", fd("packing-3"), profile=profile, tmp_path=tmp_path)
    assert record.outcome == "solved", record.error
    first = _requests(tmp_path, "integrated")[0]
    hints = ("finger", "arm reach", "clearance")
    if profile == "paper":
        assert not any(h in first for h in hints)
        assert "= sample-pose(" in first and ": (x y z theta)" in first and ": (x y yaw)" not in first
        assert "Surfaces ((lower_x, lower_y), (upper_x, upper_y))" in first  # the reference samplers' facts
    else:
        assert all(h in first for h in hints) and ": (x y yaw)" in first


# --- protocol.task_rendering --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rendering", ["atoms", "pddl"])
def test_the_task_is_written_as_the_reference_did_under_paper(tmp_path, rendering):
    record = run("adaptive-direct-pddl", "packing-3", fd("packing-3"), tmp_path=tmp_path,
                 **{"protocol.task_rendering": rendering})
    assert record.outcome == "solved", record.error  # the responder (and the simulator) read either rendering
    first = _requests(tmp_path, "pddl")[-1]
    if rendering == "atoms":
        assert "\nAtom atpose(" in first and "Conjunction\n    Atom on(" in first and "\n((pick " in first
        assert ": object\n" in first and "\n(atpose " not in first
    else:
        assert "\n(atpose " in first and "Atom " not in first and "\n((pick " not in first


def test_the_simulator_reads_the_reference_rendering():
    from llmtamp.sim.pddl_task import atom_form

    assert atom_form("Atom on(v8, v16)") == "(on v8 v16)"
    assert atom_form("  NegatedAtom clear(v3)") == "(not (clear v3))"
    assert atom_form("Atom canmove()") == "(canmove)"
    assert atom_form("(on a b)") == "(on a b)"


# --- protocol.object_names ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("names", ["opaque", "readable"])
def test_pddl_prompts_name_objects_as_pddlstream_did_under_paper(tmp_path, names):
    record = run_unique("bilevel-direct-pddl", "blocked", RefuseSecondChat(fd("blocked", "bilevel")), tmp_path=tmp_path,
                        **{"protocol.object_names": names, "protocol.llm_failure": "raise_limit"})
    assert record.outcome == "solved", record.error  # answers in aliases are read back into the scene's names
    prompts = _requests(tmp_path, "pddl")
    scene = ("green1", "table1", "plate", "left")
    if names == "opaque":
        assert not any(n in p for p in prompts for n in scene)
        assert "Atom handempty(v" in prompts[0] and any("could not be refined" in p for p in prompts)
    else:
        assert all(n in prompts[0] for n in scene)


def test_aliases_translate_both_ways_and_stay_stable():
    from llmtamp.llm_planners.names import Aliases

    a = Aliases()
    a.add(["plate", "b1", "#p0", "v0"])
    assert a.shown("(place left b1 #p0 plate) (atpose b1 v0)").count("#p0") == 1
    shown = a.shown("(on b1 plate) (atpose b1 v0)")
    assert "b1" not in shown and "plate" not in shown and a.read(shown) == "(on b1 plate) (atpose b1 v0)"
    before = dict(a.forward)
    a.add(["b2", "plate"])
    assert {k: a.forward[k] for k in before} == before and a.forward["b2"] not in before.values()
    assert a.shown_in_parens("the plate (on b1 plate)").startswith("the plate (")  # English outside () kept


# --- protocol.llm_failure = exhausted ---------------------------------------------------------------------------------
class AlwaysRefuses:
    def __call__(self, role, system, messages):
        return REFUSAL

    def close(self):
        pass


@pytest.mark.parametrize("failure,outcome", [("exhausted", "gave_up"), ("raise_limit", "timeout")])
def test_refusals_end_the_run_once_the_optimistic_space_is_exhausted_under_paper(failure, outcome):
    record = run("adaptive-direct-pddl", "blocked", AlwaysRefuses(), time_limit=15, **{"protocol.llm_failure": failure})
    assert record.outcome == outcome, record.error
    assert record.counters["pddl_fail_no_plan"] == record.llm_calls >= 1
    if failure == "raise_limit":
        assert record.llm_calls >= 3  # the limit rises and the model is asked again, until the deadline
