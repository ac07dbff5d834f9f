"""The simulator gives the answer kinds the reference saw as rates (`p_omit_values`, `p_goal`), and the paper
profile treats them as the reference did (issue 22): an INTEGRATED plan without values is bound by the
engineered sampler; a plan short of the goal is fed back as a goal failure."""

from __future__ import annotations

import pytest

from llmtamp.records import RunSpec
from llmtamp.runs import execute
from llmtamp.settings import make_settings
from llmtamp.sim.errormodel import ErrorModel


def run(planner, domain, url, model, profile, time_limit=60.0):
    return execute(RunSpec(planner=planner, domain=domain, seed=0, time_limit_s=time_limit, model=model, sim_url=url,
                           settings=make_settings(profile)))


def test_the_new_rates_are_parsed_and_bounded():
    em = ErrorModel.parse("sim:p_omit_values=1,p_goal=0.25")
    assert em.p_omit_values == 1.0 and em.rates("thinking")["p_goal"] == 0.125
    with pytest.raises(Exception, match="p_omit_values"):
        ErrorModel.parse("sim:p_omit_values=2")


@pytest.mark.parametrize("domain", ["packing-3", "blocked"])
def test_integrated_answers_without_values_solve_with_engineered_values_under_paper(domain, sim_url):
    paper = run("adaptive-direct-integrated", domain, sim_url, "sim:p_omit_values=1", "paper")
    assert paper.outcome == "solved", paper.error
    assert paper.counters["llm_integrated_values_used"] == 0 and paper.counters["llm_integrated_values_engineered"] >= 1
    own = run("adaptive-direct-integrated", domain, sim_url, "sim:p_omit_values=1", "llmtamp", time_limit=20)
    assert own.outcome != "solved" and own.counters["sample_fail_no_samples"] >= 1


def test_a_plan_short_of_the_goal_is_a_goal_failure(sim_url):
    record = run("adaptive-direct-pddl", "packing-3", sim_url, "sim:p_goal=1", "llmtamp", time_limit=20)
    assert record.outcome != "solved" and record.counters["pddl_fail_goal"] >= 1
