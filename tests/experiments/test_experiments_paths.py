"""Paths a user gives relative to where they stand: the run processes work in their own temp dirs, so the
harness must resolve every path first (a relative --db once lost each run's event log, pictures and transcripts)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


from llmtamp.cli import main
from llmtamp.experiments.isolation import Supervisor
from llmtamp.experiments.sweep import plan_runs
from llmtamp.experiments.spec import load_spec

SRC = str(Path(__file__).resolve().parents[2] / "src")

SPEC = """
name = "rel"
time_limit_s = 30
workers = 2
pictures = true
[[grid]]
planners = ["adaptive"]
domains = ["blocked"]
seeds = [0]
[[grid]]
planners = ["adaptive-direct-pddl"]
domains = ["blocked"]
models = ["scripted:{script}"]
seeds = [0]
"""


def test_study_with_a_relative_out_keeps_events_pictures_and_transcripts(tmp_path, monkeypatch):
    script = tmp_path / "answers.json"
    script.write_text(json.dumps(["--Plan--:\n(move nowhere)"] * 3))
    (tmp_path / "tiny.toml").write_text(SPEC.format(script=script))
    monkeypatch.chdir(tmp_path)
    assert main(["study", "tiny.toml", "--out", "out/tiny", "--no-progress"]) in (0, 1)
    runs = {p.name.split("__")[0]: p for p in (tmp_path / "out/tiny/results.artifacts").iterdir() if p.is_dir()}
    assert (tmp_path / "out/tiny/results.artifacts/sweeps.jsonl").is_file()  # the sweep log, beside the runs
    assert set(runs) == {"adaptive", "adaptive-direct-pddl"}
    for run in runs.values():
        events = (run / "events.jsonl").read_text().splitlines()
        assert len(events) > 2, f"{run.name}: only the harness's own events survived"
    assert (runs["adaptive"] / "plan.png").is_file() and (runs["adaptive"] / "plan.gif").is_file()
    transcripts = list((runs["adaptive-direct-pddl"] / "transcripts").glob("*.json"))
    assert transcripts and "(move nowhere)" in transcripts[0].read_text()
    assert (tmp_path / "out/tiny/report/report.md").is_file()


def test_rate_limit_state_and_artifacts_are_absolute(tmp_path, monkeypatch):
    (tmp_path / "q.toml").write_text(
        'rate_limits = { gemini = { tokens_per_minute = 1000 } }\n[[grid]]\nplanners = ["adaptive-direct-pddl"]\n'
        'domains = ["blocked"]\nmodels = ["gemini:gemini-2.5-flash"]\nseeds = 1\n')
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("GEMINI_API_KEY", "test-key-for-validation")
    (run,) = plan_runs(load_spec("q.toml"), "rel/r.sqlite")
    assert Path(run.artifacts_dir).is_absolute()
    assert Path(run.rate_limit.state_path) == tmp_path / "rel" / "r.ratelimit-gemini.sqlite"


def test_second_sweep_through_a_symlink_is_refused(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('run_fn = "llmtamp.experiments.trivial:sleeper"\noptions = { sleep_s = 30 }\n'
                    '[[grid]]\nplanners = ["adaptive"]\ndomains = ["blocked"]\nseeds = 1\n')
    db = tmp_path / "real" / "r.sqlite"
    db.parent.mkdir()
    env = {**os.environ, "PYTHONPATH": SRC}
    first = subprocess.Popen([sys.executable, "-m", "llmtamp.cli", "sweep", str(spec), "--db", str(db), "--no-progress"],
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (db.parent / "r.sqlite.lock").exists() or not (db.parent / "r.sqlite.lock").read_text():
            assert time.monotonic() < deadline and first.poll() is None
            time.sleep(0.05)
        (tmp_path / "link.sqlite").symlink_to(db)
        second = subprocess.run([sys.executable, "-m", "llmtamp.cli", "sweep", str(spec), "--db",
                                 str(tmp_path / "link.sqlite"), "--no-progress"],
                                env=env, capture_output=True, text=True, timeout=60)
        assert second.returncode == 2 and "another sweep" in second.stderr
    finally:
        first.kill()
        first.wait()


def test_a_killed_sweep_leaves_no_temp_dirs_after_the_next_start(tmp_path):
    # the run processes die with their driver; the next supervisor removes the dirs of dead ones
    spec = tmp_path / "s.toml"
    spec.write_text('run_fn = "llmtamp.experiments.trivial:sleeper"\noptions = { sleep_s = 30 }\n'
                    '[[grid]]\nplanners = ["adaptive"]\ndomains = ["blocked"]\nseeds = 1\n')
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "llmtamp.cli", "sweep", str(spec), "--db", str(tmp_path / "r.sqlite"),
                             "--no-progress"], env={**os.environ, "PYTHONPATH": SRC, "TMPDIR": str(tmp)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not list(tmp.glob(f"llmtamp-run-{proc.pid}-*/heartbeat.json")):  # the run is under way
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert list(tmp.glob(f"llmtamp-run-{proc.pid}-*"))
    old = tempfile.tempdir
    tempfile.tempdir = str(tmp)
    try:
        Supervisor("llmtamp.experiments.trivial:sleeper", 1)
    finally:
        tempfile.tempdir = old
    assert not list(tmp.glob("llmtamp-run-*"))
