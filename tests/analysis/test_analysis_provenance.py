"""The report says what ran: spec and hash, dates, machine, code, profile and changed settings, grids, models."""

from __future__ import annotations

import hashlib
import json

from llmtamp.analysis import write_report
from llmtamp.analysis.provenance import read_sweeps
from llmtamp.cli import main

SPEC = """
name = "prov"
run_fn = "llmtamp.experiments.trivial:trivial"
time_limit_s = 30
workers = 2
profile = "llmtamp"
[[grid]]
planners = ["adaptive", "bilevel"]
domains = ["blocked"]
seeds = 3
[[grid]]
planners = ["adaptive-direct-pddl"]
models = ["sim:ideal"]
domains = ["packing-3"]
seeds = [0, 1]
time_limit_s = 12
settings = { "llm.max_rounds" = 2 }
"""


def test_study_report_header_says_what_ran(tmp_path, capsys):
    spec = tmp_path / "specs" / "prov.toml"
    spec.parent.mkdir()
    spec.write_text(SPEC)
    out = tmp_path / "study"
    assert main(["study", str(spec), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    (entry,) = read_sweeps(out / "results.sqlite")
    assert entry["spec_sha256"] == hashlib.sha256(SPEC.encode()).hexdigest() and entry["spec_text"] == SPEC
    assert entry["ran"] == 8 and entry["machine"]["cpus"] >= 1
    md = (out / "report" / "report.md").read_text()
    html = (out / "report" / "report.html").read_text()
    head = md.split("## Method")[0]
    assert "## What was run" in head and "<h2>What was run</h2>" in html
    assert "- Source: results.sqlite (results store, 8 runs;" in head  # relative to the study folder
    assert f"Sweep of spec ../specs/prov.toml (SHA-256 {entry['spec_sha256'][:16]})" in head
    assert entry["started"] in head and "2 workers (local)" in head and "CPUs" in head and "Python" in head
    assert f"Code version of the runs: {entry['code_version']}" in head
    assert "profile llmtamp (8 runs): settings other than the profile's: llm.max_rounds = 2 (2 runs)" in head
    assert "Models: none (no LLM (engineered planners)); sim:ideal (SIMULATED LLM (llmtamp.sim))" in head
    assert "| adaptive, bilevel | blocked | none | 0-2 (3) | 30 | 6 |" in head
    assert "| adaptive-direct-pddl | packing-3 | sim:ideal | 0, 1 | 12 | 2 |" in head
    assert str(tmp_path) not in md and str(tmp_path) not in html  # no absolute path anywhere
    assert "~FLOPs is the paper's approximation" in md  # said where the Usage tables show ~FLOPs
    # a second report of the same store elsewhere names the store relative to its own folder, still no sweep lost
    md2 = write_report(out / "results.sqlite", tmp_path / "elsewhere" / "r")
    assert "- Source: ../study/results.sqlite (results store" in md2.read_text()


def test_report_of_a_csv_says_the_sweep_log_is_missing(tmp_path):
    from analysis_fixtures import run, write_csv

    csv = write_csv(tmp_path / "runs.csv", [run("adaptive", "blocked", s, "solved", 1.0) for s in range(3)])
    text = write_report(csv, tmp_path / "report").read_text()
    assert "- Source: runs.csv (CSV, 3 runs;" in text and "No sweep log" in text
    assert "profile llmtamp (3 runs): every setting at the profile's value" in text
    assert json.loads((tmp_path / "report" / "stats.json").read_text())["success"][0]["n"] == 3


def test_grid_rows_are_full_products_and_far_paths_are_file_names(tmp_path):
    from analysis_fixtures import run, write_csv

    from llmtamp.analysis.load import load_runs
    from llmtamp.analysis.provenance import shown_path, what_ran

    recs = [run(p, d, s, "solved", 1.0, time_limit_s=60) for p in ("adaptive", "bilevel") for d in ("blocked", "packing-3")
            for s in (0, 1)]
    recs += [run("adaptive", "rovers-2", s, "solved", 1.0, time_limit_s=60) for s in (0, 1)]
    table = load_runs(write_csv(tmp_path / "runs.csv", recs))
    grid = what_ran(table, tmp_path / "report")[-1]
    assert grid.rows == [["adaptive, bilevel", "blocked, packing-3", "none", "0, 1", "60", "8"],
                         ["adaptive", "rovers-2", "none", "0, 1", "60", "2"]]
    assert shown_path("/somewhere/else/configs/smoke.toml", tmp_path / "study" / "report") == "smoke.toml"
    assert shown_path(tmp_path / "specs" / "a.toml", tmp_path / "study" / "report") == "../specs/a.toml"
