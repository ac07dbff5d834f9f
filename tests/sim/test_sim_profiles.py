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


@pytest.mark.parametrize("profile", sorted(PROFILES))
@pytest.mark.parametrize("planner, domain", CASES)
def test_every_component_solves_under_every_profile(profile, planner, domain, sim_url):
    spec = RunSpec(planner=planner, domain=domain, seed=0, time_limit_s=90, model="sim:ideal", sim_url=sim_url,
                   settings=make_settings(profile))
    record = execute(spec)
    assert record.llm_calls >= 1
    assert record.outcome == "solved", (profile, record.error, {k: v for k, v in record.counters.items() if v})


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_poses_on_rovers_with_an_unreachable_target(profile, sim_url):
    """ADAPTIVE's first plan asks rover v0 to image o1 in the other room: the LLM sampler, like the engineered
    one, exhausts that instance without asking (it used to ask until the deadline, the simulator answering 'none')."""
    spec = RunSpec(planner="adaptive-direct-poses", domain="rovers-2", seed=1, time_limit_s=20, model="sim:ideal",
                   sim_url=sim_url, settings=make_settings(profile))
    assert execute(spec).outcome == "solved"
