"""Every LLM component solves against the simulator, refusals are recorded, and a seed replays exactly.

The runs go through `runs.execute` with the ordinary `openai:` backend talking HTTP to a simulator that runs
as a separate process, so everything the simulator answers comes from the prompt text.
"""

from __future__ import annotations

import json

import pytest

from llmtamp.records import RunSpec
from llmtamp.runs import execute

COMPONENTS = ("pddl", "poses", "pddl+poses", "integrated")


def run(planner, domain, url, model="sim:ideal", seed=0, time_limit=60.0, artifacts=None):
    spec = RunSpec(planner=planner, domain=domain, seed=seed, time_limit_s=time_limit, model=model,
                   sim_url=url, artifacts_dir=str(artifacts) if artifacts else None)
    return execute(spec)


@pytest.mark.parametrize("domain", ["blocked", "packing-3", "rovers-2"])
@pytest.mark.parametrize("component", COMPONENTS)
def test_every_component_solves_without_errors(domain, component, sim_url):
    record = run(f"adaptive-direct-{component}", domain, sim_url)
    assert record.outcome == "solved", record.error
    assert record.llm_calls >= 1 and record.valid
    role = {"pddl": "pddl", "poses": "sampling", "pddl+poses": "sampling", "integrated": "integrated"}[component]
    assert record.counters[f"tokens_{role}_input"] > 0 and record.counters[f"tokens_{role}_output"] > 0
    assert record.cost_usd == 0.0  # the simulator is priced at nothing


@pytest.mark.parametrize("domain", ["blocked", "packing-3"])
def test_model_design_solves(domain, sim_url):
    record = run("adaptive-thinking-model", domain, sim_url)
    assert record.outcome == "solved", record.error
    assert record.counters["tokens_model_input"] > 0


def test_thinking_writes_reasoning_tokens_and_bilevel_solves(sim_url):
    record = run("bilevel-thinking-pddl", "packing-3", sim_url)
    assert record.outcome == "solved", record.error
    assert record.counters["tokens_pddl_thinking"] > 0
    direct = run("bilevel-direct-pddl", "packing-3", sim_url)
    assert direct.counters["tokens_pddl_thinking"] == 0


@pytest.mark.parametrize("base", ["adaptive", "bilevel"])
@pytest.mark.parametrize("mode", ["direct", "thinking"])
@pytest.mark.parametrize("component", ["pddl", "pddl+poses", "integrated"])
def test_refusing_model_records_refusals(base, mode, component, sim_url):
    record = run(f"{base}-{mode}-{component}", "packing-3", sim_url, model="sim:p_refuse=1", time_limit=8)
    assert record.outcome != "solved"
    assert record.counters["pddl_fail_no_plan"] >= 1, record.counters


def _dialogs(directory):
    out = []
    for path in sorted((directory / "transcripts").glob("chat_*.json")):
        chat = json.loads(path.read_text())
        out.append([(t.get("user"), t.get("text"), t.get("thoughts"), t.get("usage"), t.get("response_id"))
                    for t in chat["turns"]])
    return out


def test_same_seed_same_transcripts(sim_url, tmp_path):
    model = "sim:p_invalid=0.3,p_precondition=0.3,p_format=0.2,p_collide=0.3"
    records, dialogs = [], []
    for i, seed in enumerate((3, 3, 4)):
        records.append(run("adaptive-thinking-pddl+poses", "packing-3", sim_url, model, seed, artifacts=tmp_path / str(i)))
        dialogs.append(_dialogs(tmp_path / str(i)))
    assert dialogs[0] and dialogs[0] == dialogs[1]
    assert records[0].counters == records[1].counters and records[0].outcome == records[1].outcome
    assert dialogs[2] != dialogs[0]  # another seed draws other errors (and another layout)


def test_errors_are_counted_by_kind(sim_url):
    record = run("adaptive-direct-pddl", "blocked", sim_url, "sim:p_invalid=0.5,p_precondition=0.5", seed=1)
    c = record.counters
    assert c["pddl_fail_invalid_action"] + c["pddl_fail_precondition"] >= 1, c
    collide = run("adaptive-direct-poses", "packing-3", sim_url, "sim:p_collide=0.5", seed=1)
    assert collide.counters["sample_fail_not_stable"] + collide.counters["sample_fail_collision"] >= 1 or \
        collide.backtrack_failures >= 1, collide.counters


def test_run_without_a_url_uses_a_private_server_process():
    import os

    from llmtamp.sim import launch

    record = execute(RunSpec(planner="adaptive-direct-pddl", domain="packing-3", seed=0, time_limit_s=60,
                             model="sim:ideal"))
    assert record.outcome == "solved", record.error
    server = launch._private
    assert server is not None and server.proc.pid != os.getpid() and server.proc.poll() is None
    server.stop()
    assert server.proc is None
