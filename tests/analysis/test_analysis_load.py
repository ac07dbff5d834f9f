"""Reading stores and CSVs: detection by content, missing optional columns, and clear errors on bad input."""

from __future__ import annotations

import sqlite3

import pytest
from analysis_fixtures import run, write_csv, write_store

from llmtamp.analysis.load import REQUIRED_COLUMNS, load_runs
from llmtamp.errors import ConfigError, LlmTampError, ParseError, ValidationError
from llmtamp.experiments.store import ResultsStore

RECORDS = [run("adaptive", "blocked", s, "solved" if s % 3 else "timeout", 1.0 + s, counters={"pddl_fail_goal": s})
           for s in range(6)]


def test_store_and_csv_read_the_same_records(tmp_path):
    store = load_runs(write_store(tmp_path / "runs.db", RECORDS))
    table = load_runs(write_csv(tmp_path / "runs.csv", RECORDS))
    assert store.kind == "sqlite" and table.kind == "csv"
    assert [r.to_row() for r in store.records] == [r.to_row() for r in RECORDS]
    assert [r.to_row() for r in table.records] == [r.to_row() for r in RECORDS]
    assert store.missing() == [] and table.missing() == []


def test_detection_is_by_content_not_extension(tmp_path):
    assert load_runs(write_store(tmp_path / "looks_like.csv", RECORDS)).kind == "sqlite"
    assert load_runs(write_csv(tmp_path / "looks_like.sqlite", RECORDS)).kind == "csv"


def test_reads_the_harness_results_store(tmp_path):
    with ResultsStore(tmp_path / "results.sqlite") as db:
        for r in RECORDS:
            assert db.add(r)
    table = load_runs(tmp_path / "results.sqlite")
    assert [r.to_row() for r in table.records] == [r.to_row() for r in RECORDS]


def test_store_is_opened_read_only(tmp_path):
    path = write_store(tmp_path / "runs.db", RECORDS)
    before = path.read_bytes()
    path.chmod(0o444)
    load_runs(path)
    assert path.read_bytes() == before


def test_minimal_csv_counts_missing_columns_as_zero(tmp_path):
    path = tmp_path / "elsewhere.csv"
    path.write_text("planner,domain,model,seed,outcome,run_time_s\n"
                    "adaptive,blocked,,0,solved,2.5\n"
                    "adaptive,blocked,none,1,gave_up,300\n")
    table = load_runs(path)
    assert [r.outcome for r in table.records] == ["solved", "gave_up"]
    assert table.records[0].model == "none" and table.records[0].samples_used == 0
    assert table.records[1].counters["tokens_pddl_input"] == 0
    assert "samples_used" in table.missing() and "planner" not in table.missing()


@pytest.mark.parametrize("column", REQUIRED_COLUMNS)
def test_missing_required_column(tmp_path, column):
    cols = [c for c in REQUIRED_COLUMNS if c != column]
    path = write_csv(tmp_path / "bad.csv", RECORDS, cols)
    with pytest.raises(ValidationError, match=f"missing required column.*{column}"):
        load_runs(path)


def test_missing_required_column_in_store(tmp_path):
    path = tmp_path / "bad.db"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE runs (planner TEXT, domain TEXT, seed INTEGER, outcome TEXT, run_time_s REAL)")
    con.commit()
    con.close()
    with pytest.raises(ValidationError, match="missing required column.*model"):
        load_runs(path)


def test_empty_store_and_empty_csv(tmp_path):
    with pytest.raises(ValidationError, match="no runs"):
        load_runs(write_store(tmp_path / "empty.db", []))
    with pytest.raises(ValidationError, match="no runs"):
        load_runs(write_csv(tmp_path / "header_only.csv", []))
    (tmp_path / "nothing.csv").write_text("")
    with pytest.raises(ValidationError, match="empty file"):
        load_runs(tmp_path / "nothing.csv")


def test_store_without_runs_table(tmp_path):
    path = tmp_path / "other.db"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE something (x)")
    con.commit()
    con.close()
    with pytest.raises(ValidationError, match="no table named 'runs'"):
        load_runs(path)


def test_unknown_outcome(tmp_path):
    bad = RECORDS[:2] + [run("adaptive", "blocked", 9, "exploded", 1.0)]
    with pytest.raises(ValidationError, match="unknown outcome 'exploded'"):
        load_runs(write_store(tmp_path / "bad.db", bad))
    with pytest.raises(ValidationError, match=r"line 4: unknown outcome 'exploded'"):
        load_runs(write_csv(tmp_path / "bad.csv", bad))


def test_bad_values(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("planner,domain,model,seed,outcome,run_time_s\nadaptive,blocked,none,zero,solved,1\n")
    with pytest.raises(ValidationError, match="line 2: column 'seed'"):
        load_runs(path)
    path.write_text("planner,domain,model,seed,outcome,run_time_s\nadaptive,blocked,none,0,solved,\n")
    with pytest.raises(ValidationError, match="empty value in required column 'run_time_s'"):
        load_runs(path)
    path.write_text("planner,domain,model,seed,outcome,run_time_s\nadaptive,blocked,none,0,solved,-3\n")
    with pytest.raises(ValidationError, match="negative run_time_s"):
        load_runs(path)
    path.write_text("planner,domain,model,seed,outcome,run_time_s\nadaptive,blocked,none,0,solved,1,extra\n")
    with pytest.raises(ParseError, match="more fields"):
        load_runs(path)


def test_duplicate_runs_cannot_be_paired(tmp_path):
    path = write_csv(tmp_path / "dup.csv", RECORDS + RECORDS[:1])
    with pytest.raises(ValidationError, match="more than one run for planner=adaptive domain=blocked"):
        load_runs(path)


def test_missing_file_and_binary_garbage(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_runs(tmp_path / "absent.db")
    (tmp_path / "garbage.bin").write_bytes(b"\xff\xfe\x00\x81" * 50)
    with pytest.raises(LlmTampError):
        load_runs(tmp_path / "garbage.bin")
