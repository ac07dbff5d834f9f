"""A sweep that names a `sim:` model starts one simulator process for its runs and stops it afterwards."""

from __future__ import annotations

import os
from pathlib import Path

from llmtamp.cli import main
from llmtamp.experiments.store import ResultsStore

SPEC = """
name = "simsweep"
time_limit_s = 60
workers = 2
[[grid]]
planners = ["adaptive", "adaptive-direct-pddl", "bilevel-direct-integrated"]
models = ["sim:ideal", "sim:p_invalid=0.3"]
domains = ["packing-3"]
seeds = [0]
"""


def _servers_of(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"sim-server" in cmd and str(pid).encode() in cmd:
                out.append(int(entry.name))
    return out


def test_sweep_runs_sim_models_through_one_server(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    db = tmp_path / "r.sqlite"
    assert main(["sweep", str(spec), "--db", str(db), "--no-progress"]) == 0
    with ResultsStore(db, readonly=True) as store:
        records = store.records()
    assert len(records) == 5
    assert {r.outcome for r in records} == {"solved"}, [(r.planner, r.model, r.error) for r in records]
    assert {r.model for r in records if r.llm != "none"} == {"sim:ideal", "sim:p_invalid=0.3"}
    assert _servers_of(os.getpid()) == []  # the sweep's server is stopped


def test_bad_sim_name_fails_before_any_run(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC.replace("sim:p_invalid=0.3", "sim:p_wrong=0.3"))
    assert main(["sweep", str(spec), "--db", str(tmp_path / "r.sqlite"), "--no-progress"]) == 2
    assert "p_wrong" in capsys.readouterr().err
