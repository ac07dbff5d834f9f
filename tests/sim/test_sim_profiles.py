"""Drift guard: under every prompt profile, the simulator reads each component's prompts and its answers are
accepted by that profile's parsers (PDDL, POSES, INTEGRATED on a pick-and-place and a rover domain; MODEL)."""

from __future__ import annotations

import pytest

from llmtamp.records import RunSpec
from llmtamp.runs import execute
from llmtamp.settings import make_settings
from llmtamp.settings.profiles import PROFILES

CASES = [
    ("adaptive-direct-pddl", "blocked"),
    ("adaptive-thinking-poses", "packing-3"),
    ("adaptive-direct-poses", "rovers-2"),
    ("bilevel-direct-integrated", "packing-3"),
    ("adaptive-thinking-integrated", "rovers-2"),
    ("adaptive-direct-model", "packing-3"),
]


# the paper profile's Rovers sampler keeps the reference's bugs (its target unfilled, one request per instance:
# it gives up, as the reference's did); the drift guard reads its prompts with the target named
NAMED_TARGET = {"protocol.sight_facts": "named", "protocol.sight_requests": 0}


def _settings(profile, planner, domain):
    rover_poses = domain.startswith("rovers") and planner.endswith("-poses")
    return make_settings(profile, NAMED_TARGET if rover_poses and profile == "paper" else {})


@pytest.mark.parametrize("profile", sorted(PROFILES))
@pytest.mark.parametrize("planner, domain", CASES)
def test_every_component_solves_under_every_profile(profile, planner, domain, sim_url):
    spec = RunSpec(planner=planner, domain=domain, seed=0, time_limit_s=90, model="sim:ideal", sim_url=sim_url,
                   settings=_settings(profile, planner, domain))
    record = execute(spec)
    assert record.llm_calls >= 1
    assert record.outcome == "solved", (profile, record.error, {k: v for k, v in record.counters.items() if v})


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_poses_on_rovers_with_an_unreachable_target(profile, sim_url):
    """ADAPTIVE's first plan asks rover v0 to image o1 in the other room: the LLM sampler, like the engineered
    one, exhausts that instance without asking (it used to ask until the deadline, the simulator answering 'none')."""
    spec = RunSpec(planner="adaptive-direct-poses", domain="rovers-2", seed=1, time_limit_s=20, model="sim:ideal",
                   sim_url=sim_url, settings=_settings(profile, "adaptive-direct-poses", "rovers-2"))
    assert execute(spec).outcome == "solved"


def test_the_paper_rover_sampler_never_finds_a_value_as_the_reference_did(sim_url):
    """Told no target and asked once per instance, the sampler exhausts every instance it is asked for (the
    simulator, seeing no target point, answers 'none'), so the run never solves: the reference's Rovers POSES
    solved 2-12 % of its runs. (Whether the run then ends gave_up, as the reference's did in 41-49 of 50, is
    the engine's give-up point, issue 22 point 3.)"""
    spec = RunSpec(planner="adaptive-direct-poses", domain="rovers-2", seed=0, time_limit_s=15, model="sim:ideal",
                   sim_url=sim_url, settings=make_settings("paper"))
    record = execute(spec)
    assert record.outcome in ("gave_up", "timeout"), record.error
    assert 1 <= record.llm_calls <= 6 and record.counters["sample_fail_refused"] == record.llm_calls  # one each
