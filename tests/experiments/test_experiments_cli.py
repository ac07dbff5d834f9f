"""`llmtamp sweep | status | export | study` end to end through the CLI entry point."""

import csv
import json

import pyarrow.parquet as pq
import pytest

from llmtamp.cli import main
from llmtamp.records import columns

SPEC = """
name = "cli"
run_fn = "llmtamp.experiments.trivial:sleeper"
time_limit_s = 2
grace_s = 0.5
workers = 2
options = { sleep_s = 5, solve_seeds = [0, 1] }
[[grid]]
planners = ["adaptive", "bilevel-direct-pddl"]
models = ["local:smollm2-135m"]
domains = ["blocked"]
seeds = 3
"""


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / "cli.toml"
    path.write_text(SPEC)
    return path


def test_sweep_status_export(tmp_path, spec_file, capsys):
    db = tmp_path / "out" / "r.sqlite"
    assert main(["sweep", str(spec_file), "--db", str(db), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "6 run now, 0 resumed" in err and "adaptive" in err  # the summary table
    assert main(["status", str(db), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"total": 6, "done": 6, "by_outcome": {"solved": 4, "timeout": 2}}
    assert main(["sweep", str(spec_file), "--db", str(db), "--no-progress", "--workers", "1"]) == 0
    assert "0 run now, 6 resumed" in capsys.readouterr().err
    assert main(["export", str(db), "--csv", str(tmp_path / "r.csv"), "--parquet", str(tmp_path / "r.parquet")]) == 0
    with open(tmp_path / "r.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and list(rows[0]) == columns()
    timeouts = [r for r in rows if r["outcome"] == "timeout"]
    assert {r["seed"] for r in timeouts} == {"2"} and all(int(r["iterations"]) > 0 for r in timeouts)
    assert pq.read_table(tmp_path / "r.parquet").num_rows == 6
    assert (db.parent / "r.artifacts").is_dir()


def test_cli_errors_name_the_problem(tmp_path, spec_file, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SPEC.replace("workers = 2", "workers = -2"))
    assert main(["sweep", str(bad), "--db", str(tmp_path / "r.sqlite")]) == 2
    assert "'workers'" in capsys.readouterr().err
    assert main(["sweep", str(spec_file), "--db", str(tmp_path / "r.sqlite"), "--run-fn", "nope:fn"]) == 2
    assert "run_fn 'nope:fn'" in capsys.readouterr().err
    assert main(["status", str(tmp_path / "none.sqlite"), "--json"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "none.sqlite")]) == 2
    assert not (tmp_path / "r.sqlite").exists()  # a bad spec or run_fn never creates a store


def test_study_runs_the_sweep_and_writes_the_report(tmp_path, spec_file):
    out = tmp_path / "study"
    assert main(["study", str(spec_file), "--out", str(out), "--no-progress",
                 "--run-fn", "llmtamp.experiments.trivial:trivial"]) == 0
    assert (out / "results.sqlite").exists()
    assert (out / "report" / "report.md").exists() and (out / "report" / "stats.json").exists()
