"""Isolated runs: hard limits, crashes and exceptions become records, seeds and identity are the spec's."""

import dataclasses
import json
import os
import time

import pytest

from llmtamp.errors import ConfigError
from llmtamp.experiments.isolation import Supervisor, run_one
from llmtamp.records import RunSpec

FIXTURES = "llmtamp.experiments.trivial"


def spec(tmp_path, seed=0, **kw):
    kw.setdefault("artifacts_dir", str(tmp_path / f"run{seed}"))
    return RunSpec("bilevel", "packing-3", seed, run_id=f"r{seed}", sweep_id="t", **kw)


def test_run_that_ignores_its_limit_is_killed_at_its_limit_with_its_counters(tmp_path):
    limit = 10.0  # long enough for the run to start and beat on a loaded machine (its counters are checked)
    t0 = time.monotonic()
    # the run would sleep 300 s: the bounds below are far above the kill's delay on a loaded machine (seconds)
    # and far below a run that was not killed
    rec = run_one(spec(tmp_path, time_limit_s=limit, options={"sleep_s": 300}), f"{FIXTURES}:sleeper", grace_s=0.5)
    wall = time.monotonic() - t0
    assert rec.outcome == "timeout"
    assert "hard limit" in rec.error
    assert limit <= rec.run_time_s <= limit + 60
    assert wall <= limit + 90
    # counters come from the run's last heartbeat, not zeros
    assert rec.iterations > 0 and rec.counters["pddl_fail_no_plan"] == rec.iterations
    assert (rec.planner, rec.base, rec.domain, rec.k, rec.time_limit_s) == ("bilevel", "bilevel", "packing-3", 3, limit)


def test_a_killed_run_reports_the_llm_calls_of_its_ledger_log(tmp_path):
    # the run never beats: its LLM use reaches the record only through llm_calls.jsonl, written per call
    rec = run_one(spec(tmp_path, time_limit_s=1.0), f"{FIXTURES}:llm_then_stuck", grace_s=0.5)
    assert rec.outcome == "timeout" and "hard limit" in rec.error
    assert rec.llm_calls == 2 and rec.counters["tokens_pddl_input"] > 0 and rec.counters["tokens_pddl_output"] > 0


def test_solved_inside_the_grace_only_counts_as_timeout(tmp_path):
    s = spec(tmp_path, time_limit_s=0.3, options={"sleep_s": 0.5})
    rec = run_one(s, f"{FIXTURES}:sleeper", grace_s=2.0)
    assert rec.outcome == "timeout" and "solved after the time limit" in rec.error


def test_kill_reaches_helper_processes_of_the_run(tmp_path):
    s = spec(tmp_path, time_limit_s=0.5)
    rec = run_one(s, f"{FIXTURES}:spawner", grace_s=0.2)
    assert rec.outcome == "timeout"
    pid = int((tmp_path / "run0" / "helper.pid").read_text())
    for _ in range(50):  # the helper is reparented to init; give it a moment to be reaped
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        with open(f"/proc/{pid}/stat") as fh:
            if fh.read().split()[2] == "Z":
                break
        time.sleep(0.05)
    else:
        pytest.fail(f"helper process {pid} outlived its run")


@pytest.mark.parametrize(
    "fn, message",
    [
        ("failing", "RuntimeError: planner exploded on seed 0"),
        ("crashing", "SIGSEGV"),
        ("hog", "MemoryError"),
        ("trivial_missing", "no function"),
    ],
)
def test_failures_become_error_records(tmp_path, fn, message):
    s = spec(tmp_path, time_limit_s=20, memory_limit_mb=400)
    if fn == "trivial_missing":
        with pytest.raises(ConfigError, match=message):
            run_one(s, f"{FIXTURES}:{fn}")
        return
    rec = run_one(s, f"{FIXTURES}:{fn}")
    assert rec.outcome == "error"
    assert message in rec.error
    assert rec.run_id == "r0"


def test_seed_fixes_the_run_and_artifacts_are_written(tmp_path):
    sup = Supervisor(f"{FIXTURES}:trivial", slots=2)
    specs = [spec(tmp_path, seed=s) for s in (0, 1, 0)]
    specs[2] = dataclasses.replace(specs[2], artifacts_dir=str(tmp_path / "again"))
    recs = list(sup.run(specs))
    plans = sorted(r.plan_json for r in recs)
    assert len(set(plans)) == 2  # seed 0 twice gives the same draw, seed 1 another
    run_dir = tmp_path / "run0"
    assert json.loads((run_dir / "plan.json").read_text()) == json.loads(
        next(r.plan_json for r in recs if r.seed == 0))
    events = [json.loads(line)["event"] for line in (run_dir / "events.jsonl").read_text().splitlines()]
    assert events == ["harness.start", "harness.end"]
    rec = recs[0]
    assert rec.outcome == "solved" and rec.code_version and rec.cost_usd == 0.0 and rec.flops_estimate > 0


def test_concurrent_slots_finish_stuck_and_quick_runs(tmp_path):
    sup = Supervisor(f"{FIXTURES}:sleeper", slots=2, grace_s=0.2)
    specs = [spec(tmp_path, seed=s, time_limit_s=0.6, options={"solve_seeds": [1, 2, 3]}) for s in range(4)]
    outcomes = {r.seed: r.outcome for r in sup.run(specs)}
    assert outcomes == {0: "timeout", 1: "solved", 2: "solved", 3: "solved"}


def test_runs_hash_strings_alike_across_sweeps(tmp_path):
    """Two drivers (two forkservers) give their runs the same string-hash seed, so runs repeat."""
    import subprocess
    import sys
    from pathlib import Path

    code = ("from llmtamp.experiments.isolation import run_one\nfrom llmtamp.records import RunSpec\n"
            "print(run_one(RunSpec('adaptive', 'blocked', 0), 'llmtamp.experiments.trivial:hasher').plan_json)\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONHASHSEED"}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[2] / "src")
    out = {subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
           for _ in range(2)}
    assert len(out) == 1
