"""Paths that are not what they seem (FIFOs, devices, symlinks, loops, other programs' SQLite files, stores with
undecodable text) and specs too big or too deep: each is one line and exit 2, and nothing of the user's is
replaced or modified."""

from __future__ import annotations

import hashlib
import os
import sqlite3
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from llmtamp.cli import main

SPEC = ('run_fn = "llmtamp.experiments.trivial:{fn}"\n[[grid]]\nplanners = ["adaptive", "bilevel"]\n'
        'domains = ["blocked"]\nseeds = 2\n')


def one_line_error(capsys, code, *needles):
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def cli(*argv: str, cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    """The CLI in its own process, so a command that would block forever fails the test instead of hanging it."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.run([sys.executable, "-m", "llmtamp", *argv], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=timeout)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SPEC.format(fn="trivial"))
    return path


def test_export_through_a_symlink_writes_its_target_and_keeps_the_link(tmp_path, store, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    target = tmp_path / "out" / "runs.csv"
    target.write_text("old\n")
    target.chmod(0o640)
    Path("link.csv").symlink_to("out/runs.csv")
    assert main(["export", "r.sqlite", "--csv", "link.csv", "--parquet", "link.parquet"]) == 0
    assert Path("link.csv").is_symlink() and os.readlink("link.csv") == "out/runs.csv"
    assert target.read_text().startswith("run_id,") and target.read_text().count("\n") == 5
    assert stat.S_IMODE(target.stat().st_mode) == 0o640  # the replaced file keeps its permissions
    Path("dangling.csv").symlink_to("out/new.csv")  # a link to a file not yet there: the file is made
    assert main(["export", "r.sqlite", "--csv", "dangling.csv"]) == 0
    assert Path("dangling.csv").is_symlink() and (tmp_path / "out" / "new.csv").read_text().startswith("run_id,")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["new.csv", "runs.csv"]  # no .partial left


def test_export_refuses_fifos_devices_and_loops_without_replacing_them(tmp_path, store, capsys):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    via_link = tmp_path / "to-fifo.csv"
    via_link.symlink_to(fifo)
    loop = tmp_path / "loop.csv"
    loop.symlink_to(loop)
    for path in (fifo, via_link):
        one_line_error(capsys, main(["export", str(store), "--csv", str(path)]), str(path), "not a regular file")
        one_line_error(capsys, main(["export", str(store), "--parquet", str(path)]), "not a regular file")
    one_line_error(capsys, main(["export", str(store), "--csv", str(loop)]), "loop.csv")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and via_link.is_symlink() and loop.is_symlink()
    if os.geteuid() == 0:  # a device node of our own (the character device of /dev/full), not the system's
        device = tmp_path / "full"
        os.mknod(device, stat.S_IFCHR | 0o666, os.makedev(1, 7))
        one_line_error(capsys, main(["export", str(store), "--csv", str(device)]), "not a regular file")
        assert stat.S_ISCHR(os.lstat(device).st_mode)


@pytest.mark.parametrize("command", ["status", "export", "sweep-db", "sweep-spec", "report"])
def test_a_fifo_input_is_refused_at_once(tmp_path, spec, command):
    os.mkfifo(tmp_path / "fifo")
    argv = {"status": ["status", "fifo"], "export": ["export", "fifo", "--csv", "x.csv"],
            "sweep-db": ["sweep", "s.toml", "--db", "fifo", "--no-progress"],
            "sweep-spec": ["sweep", "fifo", "--db", "r.sqlite", "--no-progress"],
            "report": ["report", "fifo", "--out", "rep"]}[command]
    proc = cli(*argv, cwd=tmp_path)  # blocked forever, waiting for a writer, before
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert "fifo" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "r.sqlite").exists()


def test_a_symlink_loop_as_the_store_is_one_line(tmp_path, spec, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("loop.sqlite").symlink_to("loop.sqlite")
    one_line_error(capsys, main(["sweep", "s.toml", "--db", "loop.sqlite", "--no-progress"]), "loop.sqlite")
    one_line_error(capsys, main(["status", "loop.sqlite"]), "loop.sqlite")
    one_line_error(capsys, main(["export", "loop.sqlite", "--csv", "x.csv"]), "loop.sqlite")
    one_line_error(capsys, main(["study", "s.toml", "--out", "loop.sqlite", "--no-progress"]), "loop.sqlite")


def test_another_programs_sqlite_file_is_refused_untouched(tmp_path, spec, capsys):
    other = tmp_path / "app.db"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE users (id INTEGER PRIMARY KEY, name TEXT)")
        conn.execute("INSERT INTO users (name) VALUES ('ada')")
    conn.close()
    before = digest(other)
    one_line_error(capsys, main(["sweep", str(spec), "--db", str(other), "--no-progress"]), "app.db",
                   "not a results store", "users")
    one_line_error(capsys, main(["status", str(other)]), "not a results store")
    assert digest(other) == before and not Path(str(other) + "-wal").exists()
    with sqlite3.connect(other) as conn:
        assert [r[0] for r in conn.execute("SELECT name FROM sqlite_master")] == ["users"]
    conn.close()
    empty = tmp_path / "empty.sqlite"  # an empty file (or a database without tables) is a new store
    empty.write_bytes(b"")
    assert main(["sweep", str(spec), "--db", str(empty), "--no-progress"]) == 0


def test_a_store_whose_text_is_not_utf8_is_refused_unmodified(tmp_path, store, spec, capsys):
    conn = sqlite3.connect(store)
    conn.execute("PRAGMA journal_mode=DELETE")  # as another tool would leave it: the sweep's WAL switch is a write
    conn.execute("UPDATE runs SET error = CAST(X'fffe41' AS TEXT) WHERE rowid = 1")
    conn.commit()
    conn.close()
    before = digest(store)
    one_line_error(capsys, main(["sweep", str(spec), "--db", str(store), "--no-progress"]), "r.sqlite", "UTF-8")
    assert digest(store) == before and not Path(str(store) + "-wal").exists()


def test_a_spec_nested_5000_levels_deep_is_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text(SPEC.format(fn="trivial") + "options = " + "[" * 5000 + "]" * 5000 + "\n")
    one_line_error(capsys, main(["sweep", str(deep), "--db", str(tmp_path / "r.sqlite"), "--no-progress"]),
                   "deep.toml", "nested too deeply")
    assert not (tmp_path / "r.sqlite").exists()


@pytest.mark.timeout(120)
def test_a_grid_of_28_million_runs_is_refused_before_it_is_built(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text('run_fn = "llmtamp.experiments.trivial:trivial"\n[[grid]]\nplanners = ["adaptive", "bilevel", '
                   '"focused", "incremental", "adaptive-direct-pddl", "bilevel-direct-pddl", "adaptive-thinking-pddl"]\n'
                   'domains = ["blocked", "packing-3", "packing-4", "rovers-2"]\nmodels = ["gemini:gemini-2.5-flash"]\n'
                   'seeds = 1000000\n')
    one_line_error(capsys, main(["sweep", str(big), "--db", str(tmp_path / "r.sqlite"), "--no-progress"]),
                   "28,000,000 runs", "limit")
    one_line_error(capsys, main(["estimate", str(big), "--model", "gemini:gemini-2.5-flash"]), "28,000,000 runs")
    assert not (tmp_path / "r.sqlite").exists()


@pytest.mark.parametrize("limit", [1, 16])
def test_an_absurd_memory_limit_is_refused_up_front(tmp_path, capsys, limit):
    path = tmp_path / "m.toml"
    path.write_text(f"memory_limit_mb = {limit}\n" + SPEC.format(fn="trivial"))
    one_line_error(capsys, main(["sweep", str(path), "--db", str(tmp_path / "r.sqlite"), "--no-progress"]),
                   "memory_limit_mb", "at least")
    path.write_text(SPEC.format(fn="trivial").replace("seeds = 2", f"seeds = 2\nmemory_limit_mb = {limit}"))
    one_line_error(capsys, main(["sweep", str(path), "--db", str(tmp_path / "r.sqlite"), "--no-progress"]),
                   "grid[0].memory_limit_mb")


def test_a_sweep_whose_runs_end_in_error_exits_1_and_says_how_many(tmp_path, capsys):
    grid = '[[grid]]\nplanners = ["{}"]\ndomains = ["blocked"]\nseeds = 2\n'
    path = tmp_path / "half.toml"
    path.write_text('run_fn = "llmtamp.experiments.trivial:trivial"\n' + grid.format("adaptive"))
    db = tmp_path / "r.sqlite"
    assert main(["sweep", str(path), "--db", str(db), "--no-progress"]) == 0
    path.write_text('run_fn = "llmtamp.experiments.trivial:trivial"\n' + grid.format("adaptive") + grid.format("bilevel"))
    failing = ["--run-fn", "llmtamp.experiments.trivial:failing"]
    capsys.readouterr()
    assert main(["sweep", str(path), "--db", str(db), "--no-progress", *failing]) == 1  # exit 0 before
    assert "2 of 4 runs ended in error" in capsys.readouterr().err
    # resumed, the error rows are still there: still 1; retried with a working run function: 0
    assert main(["sweep", str(path), "--db", str(db), "--no-progress"]) == 1
    assert "2 of 4 runs ended in error" in capsys.readouterr().err
    assert main(["sweep", str(path), "--db", str(db), "--no-progress", "--retry-errors"]) == 0
    assert "ended in error" not in capsys.readouterr().err
