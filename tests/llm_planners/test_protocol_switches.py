"""Each protocol switch, in both positions, shown by its dynamics with scripted models (docs/PROTOCOL.md).

The `paper` profile must reproduce the reference's dialog (repair until the deadline, a refusal never ends the
run, INTEGRATED values only from the LLM, no refinement feedback in ADAPTIVE, 50 placements per request, the
reference's answer formats); the `llmtamp` profile keeps our choices. Runs go through `runs.execute`.
"""

from __future__ import annotations

import itertools
import json
import re

import pytest
from llm_responders import FdResponder

from llmtamp.algorithms.instances import StreamInstance
from llmtamp.domains import make_domain
from llmtamp.errors import ProviderError
from llmtamp.identity import PlannerId
from llmtamp.llm import ScriptedModel
from llmtamp.llm_planners.integrated import IntegratedPlanner
from llmtamp.llm_planners.pddl_planner import PlanCheck
from llmtamp.llm_planners.sampler import LlmSampler
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.records import RunSpec
from llmtamp.runs import execute
from llmtamp.settings import make_settings
from llmtamp.streams.definitions import StreamDef

REFUSAL = "The goal cannot be reached with these action instances."


class Refuses:
    """The first `n` PDDL planning chats get a refusal (no --Plan--: section), then the inner responder answers."""

    def __init__(self, inner, n: int = 1):
        self.inner, self.n = inner, n

    def __call__(self, role, system, messages):
        if role == "pddl" and self.n > 0:
            self.n -= 1
            return REFUSAL
        return self.inner(role, system, messages)

    def close(self):
        self.inner.close()


def run(planner, domain, responder, profile="paper", time_limit=40.0, tmp_path=None, **overrides):
    if planner.endswith("-integrated") and isinstance(responder, FdResponder):
        # the scripted responder draws INTEGRATED values from the engineered sampler by the scene's names
        overrides = {"protocol.object_names": "readable", **overrides}
    try:
        return execute(RunSpec(planner=planner, domain=domain, seed=0, time_limit_s=time_limit,
                               llm_model=ScriptedModel(responder), settings=make_settings(profile, overrides),
                               artifacts_dir=str(tmp_path) if tmp_path else None))
    finally:
        responder.close()


def fd(domain, base="adaptive", **kw):
    return FdResponder(make_domain(domain, 0, base), **kw)


def prompts(tmp_path, role=None) -> list[str]:
    out = []
    for path in sorted((tmp_path / "transcripts").glob("chat_*.json")):
        chat = json.loads(path.read_text())
        if role is None or chat["role"] == role:
            out += [chat["system"]] + [t["user"] for t in chat["turns"]]
    return out


# --- llm.max_rounds and protocol.llm_failure -------------------------------------------------------------------
@pytest.mark.parametrize("domain", ["packing-3", "blocked"])
def test_a_refusal_then_a_plan_solves_under_raise_limit_but_gives_up_under_a_round_cap(domain):
    paper = run("adaptive-direct-pddl", domain, Refuses(fd(domain)), **{"protocol.llm_failure": "raise_limit"})
    assert paper.outcome == "solved", paper.error
    assert paper.counters["pddl_fail_no_plan"] == 1 and paper.llm_calls >= 2  # counted, then asked again
    capped = run("adaptive-direct-pddl", domain, Refuses(fd(domain)), **{"llm.max_rounds": 1, "protocol.llm_failure": "infeasible"})
    assert capped.outcome == "gave_up" and capped.llm_calls == 1
    assert run("adaptive-direct-pddl", domain, Refuses(fd(domain)), profile="llmtamp").outcome == "gave_up"


def test_repairs_continue_past_four_answers_in_one_chat_under_paper():
    def bad(answer):
        return answer.replace("--Plan--:", "--Plan--:\n(jump left b1)")

    # six invalid plans in a row, then the good one: the paper dialog repairs in the same chat until it comes
    paper = run("adaptive-direct-pddl", "packing-3", fd("packing-3", mangles=[bad] * 6))
    assert paper.outcome == "solved" and paper.counters["pddl_fail_invalid_action"] == 6
    capped = run("adaptive-direct-pddl", "packing-3", fd("packing-3", mangles=[bad] * 6), profile="llmtamp")
    assert capped.outcome == "gave_up" and capped.counters["pddl_fail_invalid_action"] == 4


def test_bilevel_a_refusal_is_not_the_end_under_raise_limit():
    assert run("bilevel-direct-pddl", "packing-3", Refuses(fd("packing-3", "bilevel")),
               **{"protocol.llm_failure": "raise_limit"}).outcome == "solved"
    assert run("bilevel-direct-pddl", "packing-3", Refuses(fd("packing-3", "bilevel")), profile="llmtamp").outcome == "gave_up"


# --- prompts: never_give_up, prompt_hints, relist_actions -----------------------------------------------------------
def test_paper_prompts_say_never_give_up_relist_actions_and_carry_no_hints(tmp_path):
    def bad(answer):
        return answer.replace("--Plan--:", "--Plan--:\n(jump left b1)")

    record = run("bilevel-direct-pddl", "blocked", fd("blocked", "bilevel", mangles=[bad]), tmp_path=tmp_path)
    assert record.outcome == "solved", record.error
    system, first, repair = prompts(tmp_path, "pddl")[:3]
    assert "Never give up" in system and "records that the geometric test" not in system  # no notes on facts
    assert "move the blocking object first" not in system
    assert "The valid ground action instances are:" in repair and first.split("Valid ground action instances")[1].split("\n")[1] in repair
    own = tmp_path / "own"
    record = run("bilevel-direct-pddl", "blocked", fd("blocked", "bilevel", mangles=[bad]), profile="llmtamp", tmp_path=own)
    system, first, repair = prompts(own, "pddl")[:3]
    assert "Never give up" not in system and "The valid ground action instances are:" not in repair
    assert "records that the geometric test" in system


# --- protocol.integrated_values ----------------------------------------------------------------------------------
def _colliding(domain):
    inst = make_domain(domain, 0, "adaptive")
    return {("sample-pose", (b, "plate")): (0.0, 0.0, 0.0) for b in inst.scene.blocks}  # every block at one spot


@pytest.mark.slow
def test_integrated_with_colliding_values_never_solves_from_engineered_samples_under_paper():
    paper = run("adaptive-direct-integrated", "packing-3", fd("packing-3", fixed=_colliding("packing-3")), time_limit=15)
    assert paper.outcome != "solved"
    assert paper.counters["llm_integrated_values_used"] > 0  # the LLM's values were bound, and nothing else
    own = run("adaptive-direct-integrated", "packing-3", fd("packing-3", fixed=_colliding("packing-3")),
              profile="llmtamp", time_limit=60)
    assert own.outcome == "solved", own.error  # the engineered sampler took over once the LLM's values failed


def test_integrated_reads_the_reference_poses_format():
    # queue: every value read is counted when bound (under task a later plan may take the task's earlier values)
    record = run("adaptive-direct-integrated", "packing-3", fd("packing-3", reference=True),
                 **{"protocol.integrated_substitution": "queue"})
    assert record.outcome == "solved", record.error
    assert record.counters["llm_integrated_values_used"] >= 3 and record.counters["sample_fail_format"] == 0


# --- protocol.integrated_substitution ------------------------------------------------------------------------
def _new_poses_in_second_chat(tmp_path, substitution):
    """(value lines of the first accepted answer, real poses the second chat's task gained from it)."""
    record = run("adaptive-direct-integrated", "packing-3", fd("packing-3", reference=True), tmp_path=tmp_path,
                 **{"protocol.integrated_substitution": substitution})
    assert record.outcome == "solved", record.error
    chats = sorted((tmp_path / "transcripts").glob("chat_*.json"))
    first, second = (json.loads(p.read_text()) for p in chats[:2])
    given = first["turns"][-1]["text"].split("--Poses--:")[1].strip().splitlines()
    initial = re.findall(r"Atom atpose\((b\d), (v\d+)\)", second["turns"][0]["user"])
    poses = re.findall(r"Atom pose\((b\d), (v\d+)\)", second["turns"][0]["user"])
    return len(given), len(set(poses) - set(initial))


def test_task_substitution_makes_every_accepted_value_an_object_at_once(tmp_path):
    given, new = _new_poses_in_second_chat(tmp_path / "task", "task")
    assert given >= 3 and new == given  # each value line of the answer is a real pose from then on
    given, new = _new_poses_in_second_chat(tmp_path / "queue", "queue")
    assert new < given  # only values the refinement bound became objects


@pytest.mark.parametrize("substitution, kept", [("task", None), ("queue", (1.0,))])
def test_task_substitution_binds_only_the_latest_answers_values(substitution, kept):
    inst = make_domain("packing-3", 0, "adaptive")
    protocol = make_settings("paper", {"protocol.integrated_substitution": substitution}).protocol
    planner = IntegratedPlanner(ScriptedModel([]), FailureCounters(), inst, protocol=protocol)
    planner.queue.put("sample-pose", ("b1", "plate"), (1.0,))  # left by an earlier answer's failed refinement
    sample_pose = StreamDef("sample-pose", "stream", ("?o", "?r"), (), ("?p",))
    planner._pending = [(StreamInstance(sample_pose, ("b2", "plate")), (2.0,))]
    planner.accepted(PlanCheck("ok", []))
    assert planner.queue.pop("sample-pose", ("b1", "plate")) == kept
    assert planner.queue.pop("sample-pose", ("b2", "plate")) == (2.0,)


# --- protocol.refinement_feedback and protocol.culprit_hint ---------------------------------------------------------
def test_adaptive_sends_no_refinement_text_under_paper(tmp_path):
    paper = run("adaptive-direct-pddl", "blocked", fd("blocked"), tmp_path=tmp_path)
    assert paper.outcome == "solved", paper.error
    assert not any("could not be refined" in p for p in prompts(tmp_path, "pddl"))
    assert paper.counters["llm_backtracking_feedback"] == 0
    own = tmp_path / "own"
    record = run("adaptive-direct-pddl", "blocked", fd("blocked"), profile="llmtamp", tmp_path=own)
    told = [p for p in prompts(own, "pddl") if "could not be refined" in p]
    assert told and "moving objects that are in the way" in told[0] and record.counters["llm_backtracking_feedback"] >= 1


def test_bilevel_feedback_shows_the_failed_plan_without_the_culprit_hint_under_paper(tmp_path):
    # on unique objects the first skeleton fails to bind (on paper's shared ones this run solved with no failure)
    record = run("bilevel-direct-pddl", "blocked", fd("blocked", "bilevel"), tmp_path=tmp_path,
                 **{"engine.optimistic_objects": "unique"})
    assert record.outcome == "solved", record.error
    told = [p for p in prompts(tmp_path, "pddl") if "could not be refined" in p]
    assert told and "The plan that failed:" in told[0] and "in the way" not in told[0]
    assert record.counters["llm_backtracking_feedback"] == len(told)


# --- POSES: request sizes, reference formats, refusals ----------------------------------------------------------------
def _sampler(domain, stream, profile, answers, **overrides):
    inst = make_domain(domain, 0, "adaptive")
    model = ScriptedModel(answers)
    counters = FailureCounters()
    protocol = make_settings(profile, overrides).protocol
    return LlmSampler(inst.llm_samplers[stream], inst, model, counters, "direct", 0, protocol=protocol), model, counters


def test_a_paper_request_asks_for_50_placements_in_the_reference_format():
    sampler, model, counters = _sampler("packing-3", "sample-pose", "paper", ["Placements:\n(0, 0.0, 0.0, 0.0)\n(1, 0.0, 0.0, 0.0)"])
    value = next(sampler.generate("b1", "plate"))
    (chat,) = model.chats
    assert "Give 50 " in chat.system and "Placements:" in chat.system and "(surface_index, yaw, x, y)" in chat.system
    assert "Surfaces ((lower_x, lower_y), (upper_x, upper_y))" in chat.turns[0]["user"]
    assert "finger" not in chat.system + chat.turns[0]["user"]  # no hints: the reference gave surfaces and extents
    assert value is not None and abs(value[0].x) < 1e-9  # (surface 0, yaw 0, x 0, y 0) read as a placement
    assert counters.sampling["format"] == 1  # surface index 1 does not exist
    own, model, _ = _sampler("packing-3", "sample-pose", "llmtamp", ["Candidates:\n(0.0, 0.0, 0.0)"])
    next(own.generate("b1", "plate"))
    assert "Give\n5 different" in model.chats[0].system or "Give 5 " in model.chats[0].system


@pytest.mark.parametrize("stream,count", [("obj-inv-visible", 3), ("com-inv-visible", 25)])
def test_rover_requests_ask_the_reference_numbers_and_read_positions(stream, count):
    inst = make_domain("rovers-2", 0, "adaptive")
    rover = sorted(inst.scene.starts)[0]
    target = "lander" if stream == "com-inv-visible" else sorted(inst.scene.objectives)[0]
    sampler, model, counters = _sampler("rovers-2", stream, "paper", ["Positions:\n(0.1 0.2)\n(9.0 9.0)"],
                                        **{"protocol.sight_facts": "named"})
    next(sampler.generate(rover, target))
    chat = model.chats[0]
    assert f"Give {count} " in chat.system and "Positions:" in chat.system and "Fixed obstacles" in chat.system
    assert "Target point: (" in chat.turns[0]["user"]  # sight_facts = named: the {target_point} bug fixed
    assert counters.sampling["format"] == 0 and sum(counters.sampling.values()) >= 1  # (9, 9) is off the floor


def test_both_formats_are_read_whichever_was_asked():
    sampler, _, counters = _sampler("packing-3", "sample-pose", "paper", ["Candidates:\n(0.0, 0.0, 0.0)"])
    assert next(sampler.generate("b1", "plate")) is not None
    own, _, _ = _sampler("packing-3", "sample-pose", "llmtamp", ["Placements:\n(0, 0.0, 0.0, 0.0)"])
    assert next(own.generate("b1", "plate")) is not None


def test_poses_solves_under_paper_with_reference_placements():
    record = run("adaptive-direct-poses", "packing-3", fd("packing-3"))
    assert record.outcome == "solved", record.error
    assert record.samples_used >= 3


# --- engine.balance -------------------------------------------------------------------------------------------------
NEVER_DOMAIN = """(define (domain never) (:requirements :strips)
  (:predicates (Seed ?s) (Val ?x) (Good ?x) (Done))
  (:action finish :parameters (?x) :precondition (and (Val ?x) (Good ?x)) :effect (Done)))"""
NEVER_STREAMS = """(define (stream never)
  (:stream sample :inputs (?s) :domain (Seed ?s) :outputs (?x) :certified (Val ?x))
  (:stream check :inputs (?x) :domain (Val ?x) :certified (Good ?x)))"""


class Slow:
    """A responder that answers as `inner` after `delay` seconds of (scripted) latency."""

    def __init__(self, inner, delay):
        self.inner, self.delay = inner, delay

    def __call__(self, role, system, messages):
        import time

        time.sleep(self.delay)
        return self.inner(role, system, messages)

    def close(self):
        self.inner.close()


def _sampling_per_plan(profile: str, delay: float, tmp_path) -> list[int]:
    """Stream evaluations between successive planning calls of ADAPTIVE-PDDL on a problem whose every plan
    fails to refine (the test never holds), with an LLM answering after `delay` seconds."""
    import itertools

    from llmtamp.algorithms.api import PDDLStreamProblem, solve
    from llmtamp.llm_planners.pddl_planner import LlmTaskPlanner
    from llmtamp.streams import from_gen_fn, from_test

    problem = PDDLStreamProblem(NEVER_DOMAIN, NEVER_STREAMS, {
        "sample": from_gen_fn(lambda s: ((i,) for i in itertools.count())), "check": from_test(lambda x: False),
    }, [("Seed", "s0")], ("Done",))
    responder = Slow(FdResponder(), delay)
    settings = make_settings(profile)
    planner = LlmTaskPlanner(ScriptedModel(responder), FailureCounters(), protocol=settings.protocol,
                             max_rounds=settings.llm.max_rounds)
    log = tmp_path / f"{profile}-{delay}.jsonl"
    try:
        solve(problem, algorithm="adaptive", max_time=3.0, planner=planner, settings=settings.engine, event_log=log)
    finally:
        planner.close()
        responder.close()
    counts, current = [], None
    for line in log.read_text().splitlines():
        event = json.loads(line)["event"]
        if event == "iteration":
            if current is not None:
                counts.append(current)
            current = 0
        elif event == "stream" and current is not None:
            current += 1
    return counts + ([current] if current else [])  # the last planning call's sampling ran until the limit


@pytest.mark.slow
def test_adaptive_balance_follows_wall_clock_under_paper_and_work_units_under_llmtamp(tmp_path):
    fast = _sampling_per_plan("llmtamp", 0.0, tmp_path)
    slow = _sampling_per_plan("llmtamp", 0.2, tmp_path)
    n = min(len(fast), len(slow))
    assert n >= 3 and fast[:n - 1] == slow[:n - 1]  # work units: the LLM's latency changes nothing
    paper = _sampling_per_plan("paper", 0.2, tmp_path)
    # wall-clock: each planning call (LLM latency included) buys ratio x its seconds of sampling, which at
    # these cheap streams is many times the work-unit grant
    assert paper and max(paper) > 3 * max(fast[:n])


# --- protocol.quota_error --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("profile,outcome", [("paper", "token_limit"), ("llmtamp", "error")])
def test_a_quota_error_after_the_retries_is_a_token_limit_under_paper(profile, outcome):
    def quota(role, system, messages):
        raise ProviderError("rate_limit", "429 RESOURCE_EXHAUSTED after 6 retries", status=429)

    class Responder:
        __call__ = staticmethod(quota)

        def close(self):
            pass

    record = run("adaptive-direct-pddl", "packing-3", Responder(), profile=profile)
    assert record.outcome == outcome


# --- settings: typed, validated, stored ------------------------------------------------------------------------------
def test_switches_are_validated_and_stored_with_the_record():
    from llmtamp.errors import ConfigError

    with pytest.raises(ConfigError, match="protocol.answer_format"):
        make_settings("paper", {"protocol.answer_format": "xml"})
    with pytest.raises(ConfigError, match="protocol.placements_per_request"):
        make_settings("paper", {"protocol.placements_per_request": 0})
    with pytest.raises(ConfigError, match="unknown setting"):
        make_settings("paper", {"protocol.give_up_early": True})
    record = run("adaptive-direct-pddl", "packing-3", fd("packing-3"), **{"protocol.culprit_hint": "true"})
    stored = json.loads(record.settings_json)
    assert record.profile == "paper" and stored["protocol.culprit_hint"] is True
    assert stored["protocol.answer_format"] == "reference" and stored["llm.max_rounds"] == 0
    assert PlannerId.parse(record.planner).llm == "pddl"


def test_planners_run_under_both_profiles_with_integrated_and_pddl_poses():
    for planner in ("adaptive-direct-pddl+poses", "bilevel-direct-integrated"):
        base = PlannerId.parse(planner).base
        for profile in ("paper", "llmtamp"):
            # BILEVEL-INTEGRATED under paper re-plans after each refinement failure (13 LLM calls, ~40 s here)
            record = run(planner, "packing-3", fd("packing-3", base), profile=profile, time_limit=120)
            assert record.outcome == "solved", (planner, profile, record.error)


def test_integrated_prompt_asks_the_reference_format_under_paper():
    inst = make_domain("rovers-2", 0, "adaptive")
    planner = IntegratedPlanner(ScriptedModel([]), FailureCounters(), inst, protocol=make_settings("paper").protocol)
    from llmtamp.pddl.parser import parse_domain

    system = planner.system_prompt(parse_domain(inst.problem.domain_pddl, "domain.pddl"))
    assert "--Configurations--:" in system and "--Values--:" not in system and "Never give up" in system
    planner.close()


# --- MODEL: protocol.model_invalid, model_conditional_effects, model_action_notes ------------------------------------
class _Fixed:
    def __init__(self, answer):
        self.answer = answer

    def __call__(self, role, system, messages):
        return self.answer

    def close(self):
        pass


@pytest.mark.parametrize("profile,outcome", [("paper", "invalid_abstraction"), ("llmtamp", "timeout")])
def test_a_model_run_without_an_abstraction(profile, outcome):
    record = run("adaptive-direct-model", "blocked", _Fixed("I would rather not."), profile=profile, time_limit=3)
    assert record.outcome == outcome and record.error == "no usable abstraction before the deadline"
    assert record.counters["model_fail_format"] >= 1 and record.counters["pddl_fail_no_plan"] == 0


def test_a_model_that_keeps_refusing_gives_up_after_max_rounds_under_llmtamp_and_runs_out_the_time_under_paper():
    refusal = _Fixed("--Cannot--:\nThese functions cannot express the task.")
    record = run("adaptive-direct-model", "packing-3", refusal, profile="llmtamp", time_limit=30, **{"llm.max_rounds": 3})
    assert record.outcome == "gave_up" and record.llm_calls == 3 and record.counters["model_fail_refused"] == 3
    assert "declined to write an abstraction 3 times in a row" in record.error
    assert "These functions cannot express the task." in record.error and record.run_time_s < 30
    record = run("adaptive-direct-model", "packing-3", refusal, profile="paper", time_limit=2)
    assert record.outcome == "invalid_abstraction" and record.counters["model_fail_refused"] > 3


def test_refusals_count_only_in_a_row():
    answers = itertools.cycle(["--Cannot--:\nno", "--Cannot--:\nno", "not an abstraction"])

    class InTurn(_Fixed):
        def __call__(self, role, system, messages):
            return next(self.answer)

    record = run("adaptive-direct-model", "packing-3", InTurn(answers), profile="llmtamp", time_limit=3,
                 **{"llm.max_rounds": 3})
    assert record.outcome == "timeout", record.error
    assert record.counters["model_fail_refused"] >= 4


def test_conditional_effects_are_refused_with_feedback_under_paper():
    from test_llm_model import faithful_answer

    from llmtamp.llm_planners import model_design as M

    domain = make_domain("packing-3", 0)
    cat = M.catalog(domain)
    good = faithful_answer(domain, M.problem_prompt(domain, cat))
    when = good.replace(":effect (and (AtGrasp", ":effect (and (when (CanMove) (CanMove)) (AtGrasp", 1)
    assert when != good
    for conditional, refused in ((False, True), (True, False)):
        counters = FailureCounters()
        protocol = make_settings("llmtamp", {"protocol.model_conditional_effects": conditional}).protocol
        model = ScriptedModel([when, good])
        result = M.run_design(domain, model, counters, "direct", 0, deadline=__import__("time").monotonic() + 60,
                              probe_s=30.0, protocol=protocol)
        assert result.accepted
        assert (counters.model["conditional_effects"] == 1) == refused
        chat = model.chats[0]
        assert ("Conditional effects (when ...) are not supported" in chat.system) == refused
        if refused:
            assert "conditional effects (when ...) are not supported" in chat.turns[1]["user"]
    paper = M.problem_prompt(domain, M.catalog(domain, action_notes=False))
    assert "needs every other block clear" not in paper and "needs every other block clear" in M.problem_prompt(domain, cat)
