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


def test_study_and_sweep_say_on_stdout_where_results_and_report_are(tmp_path, spec_file, capsys):
    out = tmp_path / "study"
    assert main(["study", str(spec_file), "--out", str(out), "--no-progress",
                 "--run-fn", "llmtamp.experiments.trivial:trivial"]) == 0
    stdout = capsys.readouterr().out
    figures = len(list((out / "report" / "figures").glob("*.png")))
    assert figures > 0
    assert stdout.splitlines() == [f"results: {out / 'results.sqlite'} (6 runs)",
                                   f"report: {out / 'report' / 'report.md'} (+ .html, {figures} figures)"]
    db = tmp_path / "r.sqlite"
    assert main(["sweep", str(spec_file), "--db", str(db), "--no-progress",
                 "--run-fn", "llmtamp.experiments.trivial:trivial"]) == 0
    assert capsys.readouterr().out.splitlines() == [f"results: {db} (6 runs)",
                                                    f"report: llmtamp report {db} --out DIR"]


def test_tables_off_a_terminal_are_tab_separated_and_never_wrap_names():
    import io

    from rich.console import Console

    from llmtamp.experiments.display import SweepProgress, print_summary
    from llmtamp.records import RunRecord

    model = "sim:p_invalid=0.1,p_precondition=0.1,p_collide=0.2"
    records = [RunRecord(planner="adaptive-direct-pddl+poses", model=model, domain="packing-3", seed=s,
                         outcome="solved" if s else "timeout", run_time_s=1.0 + s) for s in range(3)]
    buf = io.StringIO()
    console = Console(file=buf, width=80)  # not a terminal, as a log file or a pipe
    with SweepProgress(3, [], console=console) as progress:
        for r in records:
            progress.update(r)
    print_summary(console, records, "smoke: 3 run now, 0 resumed")
    lines = buf.getvalue().splitlines()
    assert lines[:3] == [f"run {i + 1}/3: adaptive-direct-pddl+poses packing-3 {model} seed {i}: "
                         f"{'solved' if i else 'timeout'} in {1.0 + i:.2f} s" for i in range(3)]
    assert lines[3:] == ["# smoke: 3 run now, 0 resumed",
                         "planner\tmodel\tdomain\truns\tsuccess\toutcomes\tmedian s (solved)",
                         f"adaptive-direct-pddl+poses\t{model}\tpacking-3\t3\t67%\tsolved=2 timeout=1\t2.50"]
