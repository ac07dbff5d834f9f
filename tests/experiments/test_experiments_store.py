"""Results store: schema, write-once rows, status, CSV/Parquet export, refusal of foreign files."""

import csv
import sqlite3

import pyarrow.parquet as pq
import pytest

from llmtamp.errors import ConfigError, StoreError
from llmtamp.experiments.store import ResultsStore
from llmtamp.records import RunRecord, RunSpec, columns


def record(seed, outcome="solved", **kw):
    rec = RunRecord(run_id=f"r{seed}", planner="adaptive", base="adaptive", domain="blocked", k=1, seed=seed,
                    outcome=outcome, **kw)
    rec.counters["tokens_pddl_input"] = 7 * seed
    return rec


def test_schema_is_the_run_record_and_rows_round_trip(tmp_path):
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        assert store.add(record(1, valid=True, cost_usd=None, plan_json='["a"]'))
        assert not store.add(record(1, outcome="error"))  # written once: the first record stays
    conn = sqlite3.connect(db)
    assert [r[1] for r in conn.execute("PRAGMA table_info(runs)")] == columns()
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    pk = [r[1] for r in conn.execute("PRAGMA table_info(runs)") if r[5]]
    assert pk == ["run_id"]
    with ResultsStore(db, readonly=True) as store:
        (back,) = store.records()
    assert back.outcome == "solved" and back.valid is True and back.cost_usd is None
    assert back.counters["tokens_pddl_input"] == 7 and back.plan() == ["a"]


def test_status_counts_planned_and_done(tmp_path):
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        store.plan([RunSpec("adaptive", "blocked", s, run_id=f"r{s}") for s in range(5)])
        store.plan([RunSpec("adaptive", "blocked", 0, run_id="r0")])  # idempotent
        store.add(record(0))
        store.add(record(1, outcome="timeout"))
        store.add(record(2, outcome="timeout"))
        assert store.status() == {"total": 5, "done": 3, "by_outcome": {"solved": 1, "timeout": 2}}
        assert store.completed_keys() == {("adaptive", "blocked", "none", s) for s in range(3)}


def test_export_csv_and_parquet(tmp_path):
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        for s in range(3):
            store.add(record(s, cost_usd=0.5 if s else None, run_time_s=1.5 * s))
        assert store.export_csv(tmp_path / "r.csv") == 3
        assert store.export_parquet(tmp_path / "r.parquet") == 3
    with open(tmp_path / "r.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == columns() and [r["seed"] for r in rows] == ["0", "1", "2"]
    table = pq.read_table(tmp_path / "r.parquet")
    assert table.column_names == columns()
    assert table.column("cost_usd").to_pylist() == [None, 0.5, 0.5]
    assert table.column("tokens_pddl_input").to_pylist() == [0, 7, 14]
    assert table.column("valid").type == "bool"


def test_export_makes_missing_folders_and_a_failed_export_keeps_the_old_file(tmp_path, monkeypatch):
    with ResultsStore(tmp_path / "r.sqlite") as store:
        store.add(record(0))
        out = tmp_path / "new" / "deeper" / "r.csv"
        assert store.export_csv(out) == 1
        before = out.read_text()
        store.add(record(1))
        monkeypatch.setattr(csv.DictWriter, "writerows", lambda self, rows: (_ for _ in ()).throw(OSError("disk full")))
        with pytest.raises(OSError, match="disk full"):
            store.export_csv(out)
    assert out.read_text() == before
    assert [p.name for p in out.parent.iterdir()] == ["r.csv"]  # no partial file left behind


def test_foreign_or_missing_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        ResultsStore(tmp_path / "nope.sqlite", readonly=True)
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE runs (x INTEGER)")
    with pytest.raises(ConfigError, match="does not match"):
        ResultsStore(other)
    text = tmp_path / "text.sqlite"
    text.write_text("not a database at all, just text" * 10)
    with pytest.raises(StoreError, match="not a results store"):
        ResultsStore(text, readonly=True)
