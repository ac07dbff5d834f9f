"""FLOP and dollar estimates of a run record."""

import pytest

from llmtamp.metrics import CPU_FLOPS_PER_SECOND, cost_usd, flops_estimate
from llmtamp.records import RunRecord


def llm_record(model, **tokens):
    rec = RunRecord(planner="adaptive-direct-pddl", base="adaptive", llm="pddl", model=model, cpu_time_s=3.0)
    rec.counters.update(tokens)
    return rec


def test_engineered_planner_is_charged_cpu_seconds_and_no_dollars():
    rec = RunRecord(planner="adaptive", base="adaptive", cpu_time_s=2.0)
    assert flops_estimate(rec) == 2.0 * CPU_FLOPS_PER_SECOND
    assert cost_usd(rec) == 0.0


def test_llm_planner_flops_follow_the_paper():
    rec = llm_record("gemini:gemini-2.5-flash", tokens_pddl_input=1000, tokens_sampling_output=500)
    assert flops_estimate(rec) == 2 * 1500 * 1e10  # CPU time is not added for LLM planners


def test_cost_from_the_price_table_unknown_is_none():
    rec = llm_record("gemini:gemini-2.5-flash", tokens_pddl_input=1_000_000, tokens_pddl_thinking=1_000_000,
                     tokens_pddl_output=1_000_000)
    # list price: input 0.30 $/M, output (and thinking) 2.50 $/M
    assert cost_usd(rec) == pytest.approx(0.30 + 2 * 2.50)
    assert cost_usd(llm_record("somecloud:mystery-model", tokens_pddl_input=10)) is None
    assert cost_usd(llm_record("local:smollm2-135m", tokens_pddl_input=10)) == 0.0


def test_the_runs_own_cost_is_kept():
    rec = llm_record("somecloud:mystery-model", tokens_pddl_input=10)
    rec.cost_usd = 0.125
    assert cost_usd(rec) == 0.125
