"""Every CLI entry point turns bad paths, full disks, corrupt stores and unreachable services into one line
on stderr and a non-zero exit, never a traceback."""

from __future__ import annotations

import hashlib
import os
import socket
import sqlite3
import subprocess
from pathlib import Path

import pytest

from llmtamp.cli import main
from llmtamp.experiments.store import ResultsStore
from llmtamp.records import RunRecord

SPEC = ('run_fn = "llmtamp.experiments.trivial:trivial"\n[[grid]]\nplanners = ["adaptive", "bilevel"]\n'
        'domains = ["blocked"]\nseeds = {seeds}\n')


def one_line_error(capsys, code, *needles):
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SPEC.format(seeds=2))
    return path


def test_bad_output_paths(tmp_path, spec, store, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    a_dir = tmp_path / "a_dir"
    a_dir.mkdir()
    one_line_error(capsys, main(["sweep", str(spec), "--db", str(a_dir), "--no-progress"]), "a_dir", "directory")
    one_line_error(capsys, main(["sweep", str(spec), "--db", str(a_file / "r.sqlite"), "--no-progress"]), "a_file")
    one_line_error(capsys, main(["study", str(spec), "--out", str(a_file), "--no-progress"]), "a_file")
    one_line_error(capsys, main(["export", str(store), "--csv", str(a_dir)]), "a_dir")
    one_line_error(capsys, main(["export", str(store), "--csv", str(a_file / "x.csv")]), "a_file")
    one_line_error(capsys, main(["export", str(store), "--parquet", str(a_dir)]), "a_dir")
    one_line_error(capsys, main(["status", str(a_dir)]), "a_dir")
    one_line_error(capsys, main(["solve", "blocked", "--out", str(a_file), "--time-limit", "5"]), "a_file")
    one_line_error(capsys, main(["solve", "blocked", "--planner", "adaptive-direct-pddl", "--model", "local",
                                 "--cache", str(a_dir), "--time-limit", "5"]), "a_dir")
    one_line_error(capsys, main(["show", "blocked", "--out", str(a_file)]), "a_file")


@pytest.mark.parametrize("change", ["time_limit_s = 7\n", 'profile = "paper"\n', 'settings = { "llm.max_rounds" = 2 }\n'])
def test_resuming_with_another_time_limit_or_settings_is_refused(tmp_path, store, capsys, change):
    # the stored runs ran under the spec's defaults: taking them as runs of the changed spec would be a silent lie
    changed = tmp_path / "changed.toml"
    changed.write_text(change + SPEC.format(seeds=3))
    before = store.read_bytes()
    one_line_error(capsys, main(["sweep", str(changed), "--db", str(store), "--no-progress"]), "r.sqlite", "another")
    assert store.read_bytes() == before
    same = tmp_path / "same.toml"
    same.write_text(SPEC.format(seeds=3))
    assert main(["sweep", str(same), "--db", str(store), "--no-progress"]) == 0  # unchanged: resumes


def test_export_refuses_targets_that_would_lose_data(tmp_path, store, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = store.read_bytes()
    # the store itself, by another spelling: the export would have replaced the results with a CSV
    one_line_error(capsys, main(["export", "r.sqlite", "--csv", "./r.sqlite"]), "r.sqlite", "results store")
    one_line_error(capsys, main(["export", "r.sqlite", "--parquet", str(store)]), "r.sqlite", "results store")
    assert store.read_bytes() == before
    with ResultsStore(store, readonly=True) as s:
        assert len(s.rows()) == 4
    # one file for both formats: the Parquet file would silently replace the CSV
    one_line_error(capsys, main(["export", "r.sqlite", "--csv", "x.csv", "--parquet", "./x.csv"]), "x.csv")
    assert not (tmp_path / "x.csv").exists()
    # folders, named without a file name
    for folder in (".", "..", "./"):
        one_line_error(capsys, main(["export", "r.sqlite", "--csv", folder]), "folder")


@pytest.mark.parametrize("argv", [
    ["solve", "blocked", "--seed", "-1"],
    ["solve", "blocked", "--seed", str(10**30)],
    ["solve", "blocked", "--time-limit", "1e300"],
    ["show", "blocked", "--seed", "-3", "--out", "x"],
])
def test_bad_numbers_on_the_command_line(argv, capsys):
    one_line_error(capsys, main(argv))


class _FullDisk:
    """The store's connection, failing every insert of a run as SQLite does when the disk is full."""

    def __init__(self, conn):
        self._conn = conn

    def execute(self, sql, *args):
        if sql.startswith("INSERT INTO runs"):
            raise sqlite3.OperationalError("database or disk is full")
        return self._conn.execute(sql, *args)

    def __getattr__(self, name):
        return getattr(self._conn, name)


def test_a_full_disk_during_a_sweep_is_one_line(tmp_path, spec, store, capsys, monkeypatch):
    real_add = ResultsStore.add

    def add(self, record):
        if not isinstance(self.conn, _FullDisk):
            self.conn = _FullDisk(self.conn)
        return real_add(self, record)

    monkeypatch.setattr(ResultsStore, "add", add)
    spec.write_text(SPEC.format(seeds=4))
    one_line_error(capsys, main(["sweep", str(spec), "--db", str(store), "--no-progress"]), "r.sqlite", "disk is full")
    monkeypatch.undo()
    with ResultsStore(store, readonly=True) as s:
        assert len(s.rows()) == 4  # the rows of the first sweep are intact


@pytest.fixture
def tiny_fs(tmp_path):
    """A 256 KiB tmpfs (root only; skipped elsewhere)."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)],
                                           capture_output=True).returncode != 0:
        pytest.skip("needs root to mount a tmpfs")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_really_full_disk_during_a_sweep_is_one_line(tiny_fs, spec, capsys):
    db = tiny_fs / "r.sqlite"
    assert main(["sweep", str(spec), "--db", str(db), "--no-progress"]) == 0
    capsys.readouterr()
    try:
        with open(tiny_fs / "filler", "wb") as fh:  # take all the space that is left
            while True:
                fh.write(b"\0" * 4096)
                fh.flush()
    except OSError:
        pass
    filler = tiny_fs / "filler"
    os.truncate(filler, max(0, filler.stat().st_size - 48 * 1024))  # room to open the store, not for 80 rows
    spec.write_text(SPEC.format(seeds=40))
    code = main(["sweep", str(spec), "--db", str(db), "--no-progress"])
    one_line_error(capsys, code, "r.sqlite", "disk is full")


def _corrupt(db: Path) -> None:
    data = bytearray(db.read_bytes())
    page = 4096
    assert len(data) > 6 * page
    data[3 * page:5 * page] = os.urandom(2 * page)
    db.write_bytes(bytes(data))


def test_a_corrupt_store_is_refused_and_never_rewritten(tmp_path, spec, capsys):
    db = tmp_path / "big.sqlite"
    with ResultsStore(db) as s:
        for i in range(400):
            s.add(RunRecord(run_id=f"r{i}", planner="adaptive", domain="blocked", model="none", seed=i,
                            outcome="solved", error="x" * 200))
    _corrupt(db)
    before = hashlib.sha256(db.read_bytes()).hexdigest()
    one_line_error(capsys, main(["status", str(db)]), "big.sqlite", "corrupt")
    one_line_error(capsys, main(["export", str(db), "--csv", str(tmp_path / "x.csv")]), "big.sqlite")
    one_line_error(capsys, main(["sweep", str(spec), "--db", str(db), "--no-progress"]), "big.sqlite", "corrupt")
    assert hashlib.sha256(db.read_bytes()).hexdigest() == before
    assert not Path(str(db) + "-wal").exists()


def test_a_wal_store_on_a_read_only_medium_can_be_read(tiny_fs, spec, capsys):
    db = tiny_fs / "r.sqlite"
    assert main(["sweep", str(spec), "--db", str(db), "--no-progress"]) == 0
    capsys.readouterr()
    assert subprocess.run(["mount", "-o", "remount,ro", str(tiny_fs)], capture_output=True).returncode == 0
    assert main(["status", str(db), "--json"]) == 0
    assert '"done": 4' in capsys.readouterr().out
    out = tiny_fs.parent / "out"
    assert main(["export", str(db), "--csv", str(out / "r.csv")]) == 0 and (out / "r.csv").exists()
    assert main(["report", str(db), "--out", str(out / "report")]) == 0, capsys.readouterr().err  # B6: failed
    assert (out / "report" / "report.md").exists()
    one_line_error(capsys, main(["sweep", str(spec), "--db", str(db), "--no-progress"]), "r.sqlite")


@pytest.mark.timeout(60)
def test_an_unreachable_dask_scheduler_is_one_line(tmp_path, spec, capsys):
    pytest.importorskip("distributed")
    import dask

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        code = main(["sweep", str(spec), "--db", str(tmp_path / "d.sqlite"), "--no-progress", "--executor", "dask",
                     "--scheduler", f"tcp://127.0.0.1:{port}"])
    one_line_error(capsys, code, "cannot reach the Dask scheduler", str(port))
