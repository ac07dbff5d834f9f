"""LLM runs keep their evidence and accounting however they end: provider failures, answers running out,
token limits and hard kills (transcripts and the token ledger are written per message)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from llmtamp.llm import ProviderLimits
from llmtamp.llm.scripted import ScriptedModel
from llmtamp.llm_planners.sampler import HEADER
from llmtamp.records import RunSpec
from llmtamp.runs import execute

SRC = str(Path(__file__).resolve().parents[2] / "src")


def test_a_model_run_whose_answers_run_out_keeps_its_accounting_and_transcripts(tmp_path):
    spec = RunSpec(planner="adaptive-direct-model", domain="blocked", seed=0, time_limit_s=30, model="scripted:two",
                   artifacts_dir=str(tmp_path), llm_model=ScriptedModel(["no abstraction here", "nor here"]))
    record = execute(spec)
    assert record.outcome == "error" and "script_exhausted" in record.error
    assert record.llm_calls == 2 and record.counters["tokens_model_input"] > 0
    assert record.counters["model_fail_format"] + record.counters["model_fail_refused"] >= 1  # MODEL counters (schema 3)
    (transcript,) = (tmp_path / "transcripts").glob("chat_*_model.json")
    turns = json.loads(transcript.read_text())["turns"]
    assert len(turns) == 3 and "script_exhausted" in turns[-1]["error"]
    assert len((tmp_path / "llm_calls.jsonl").read_text().splitlines()) == 2


def test_a_poses_token_limit_ends_the_run_at_once():
    model = ScriptedModel([f"{HEADER}\n(0.0, 0.0, 0.0)"] * 50, limits=ProviderLimits(input_tokens_per_prompt=10))
    started = time.monotonic()
    record = execute(RunSpec(planner="adaptive-direct-poses", domain="packing-3", seed=0, time_limit_s=60,
                             model="scripted:tiny", llm_model=model))
    assert record.outcome == "token_limit" and "per-prompt limit" in record.error
    assert time.monotonic() - started < 30 and record.run_time_s < 30  # not relabelled at the end of the limit
    assert record.counters["tokens_sampling_input"] == 0  # a refused prompt is not billed


@pytest.mark.timeout(60)
def test_a_dead_provider_ends_a_poses_run_promptly(fake_provider, keys):
    fake_provider.then(*[{"kind": "status", "code": 401}] * 20)
    started = time.monotonic()
    record = execute(RunSpec(planner="adaptive-direct-poses", domain="packing-3", seed=0, time_limit_s=60,
                             model="openai:gpt-5-mini", options={},
                             llm_model=_openai(fake_provider)))
    assert record.outcome == "error" and "auth" in record.error
    assert time.monotonic() - started < 30


def _openai(fake):
    from llmtamp.llm import open_model

    return open_model("openai:gpt-5-mini", base_url=fake.url + "/v1")


@pytest.mark.timeout(90)
def test_a_sigkilled_run_keeps_its_transcript_and_ledger(tmp_path, fake_provider, keys):
    # the first answer comes, the second never does: the run is killed while waiting for it
    fake_provider.then({"kind": "ok", "text": "--Plan--:\n(move nowhere)"}, *[{"kind": "slow", "delay": 60}] * 3)
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": SRC, "OPENAI_API_KEY": keys["openai"],
           "OPENAI_BASE_URL": fake_provider.url + "/v1", "HOME": str(tmp_path)}
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "llmtamp.cli", "solve", "blocked", "--planner", "adaptive-direct-pddl",
                             "--model", "openai:gpt-5-mini", "--time-limit", "60", "--out", str(out)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while len(fake_provider.requests) < 2:
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.05)
        time.sleep(0.3)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    (transcript,) = (out / "transcripts").glob("chat_*_pddl.json")
    turns = json.loads(transcript.read_text())["turns"]
    assert turns[0]["text"] == "--Plan--:\n(move nowhere)" and turns[1]["pending"] and turns[1]["user"]
    (line,) = (out / "llm_calls.jsonl").read_text().splitlines()
    assert json.loads(line)["role"] == "pddl" and json.loads(line)["input"] > 0
    assert (out / "events.jsonl").read_text().count("\n") >= 1
