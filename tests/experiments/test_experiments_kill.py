"""A sweep killed with SIGKILL at arbitrary moments, then resumed: one row per run, nothing lost."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from llmtamp.cli import main
from llmtamp.experiments.spec import load_spec
from llmtamp.experiments.store import ResultsStore
from llmtamp.experiments.sweep import artifacts_root

SRC = str(Path(__file__).resolve().parents[2] / "src")

SPEC = """
name = "killme"
run_fn = "llmtamp.experiments.trivial:sleeper"
time_limit_s = 20
workers = 2
options = { sleep_s = 0.3 }
[[grid]]   # one stuck run, in flight at each kill: it must die with the driver, not at its own limit
planners = ["focused"]
domains = ["blocked"]
seeds = 1
time_limit_s = 4
options = { sleep_s = 60 }
[[grid]]
planners = ["adaptive", "bilevel"]
domains = ["blocked", "packing-3"]
seeds = 4
"""


def count_rows(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
        try:
            return conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.OperationalError:  # the driver has not created the table yet
        return 0


def start_sweep(spec: Path, db: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": SRC}
    return subprocess.Popen([sys.executable, "-m", "llmtamp.cli", "sweep", str(spec), "--db", str(db), "--no-progress"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def kill_when(proc: subprocess.Popen, db: Path, rows: int, kill: bool = True) -> None:
    deadline = time.monotonic() + 60
    while count_rows(db) < rows and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    if kill:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()


def assert_no_live_runs(db: Path) -> None:
    """Runs in flight when the driver died must not keep running (they die with the forkserver)."""
    for pid_file in artifacts_root(db).glob("*/sleeper.pid"):
        pid = int(pid_file.read_text())
        for _ in range(40):  # well under the stuck run's own limit (4 s + grace)
            try:
                with open(f"/proc/{pid}/stat") as fh:
                    if fh.read().split()[2] == "Z":
                        break
            except FileNotFoundError:
                break
            time.sleep(0.05)
        else:
            raise AssertionError(f"run process {pid} outlived the killed sweep")


def test_sigkill_mid_sweep_then_resume_gives_one_row_per_run(tmp_path, capsys):
    spec_path = tmp_path / "killme.toml"
    spec_path.write_text(SPEC)
    db = tmp_path / "results.sqlite"
    expected = {r.run_id for r in load_spec(spec_path).runs()}
    assert len(expected) == 17

    proc = start_sweep(spec_path, db)
    kill_when(proc, db, rows=1, kill=False)
    # while it runs: status reads the store, and a second driver is refused rather than corrupting it
    assert main(["status", str(db), "--json"]) == 0
    status = json.loads(capsys.readouterr().out)
    assert status["total"] == 17 and 1 <= status["done"] < 17
    assert main(["sweep", str(spec_path), "--db", str(db), "--no-progress"]) == 2
    assert "another sweep" in capsys.readouterr().err
    kill_when(proc, db, rows=3)
    first = count_rows(db)
    assert 3 <= first < len(expected)
    assert_no_live_runs(db)
    with ResultsStore(db, readonly=True) as store:
        before = {r["run_id"]: r for r in store.rows()}

    kill_when(start_sweep(spec_path, db), db, rows=first + 2)  # a second kill, during the resume
    assert_no_live_runs(db)

    proc = start_sweep(spec_path, db)
    assert proc.wait(timeout=120) == 0
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    ids = [r[0] for r in conn.execute("SELECT run_id FROM runs")]
    conn.close()
    assert sorted(ids) == sorted(expected)  # exactly one row per run
    with ResultsStore(db, readonly=True) as store:
        after = {r["run_id"]: r for r in store.rows()}
        assert store.status() == {"total": 17, "done": 17, "by_outcome": {"solved": 16, "timeout": 1}}
    assert all(after[i] == row for i, row in before.items())  # completed runs were not redone


def test_sigterm_stops_the_sweep_and_its_runs(tmp_path):
    spec_path = tmp_path / "killme.toml"
    spec_path.write_text(SPEC)
    db = tmp_path / "results.sqlite"
    proc = start_sweep(spec_path, db)
    kill_when(proc, db, rows=2, kill=False)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 130
    assert_no_live_runs(db)
    with ResultsStore(db, readonly=True) as store:
        assert 2 <= store.status()["done"] < 17


def test_a_sigkilled_sweep_leaves_no_temp_folders_after_the_next_sweep(tmp_path):
    """multiprocessing's pymp-* folder of a SIGKILLed driver stayed in TMPDIR for good (its name has no owner);
    now it sits in a folder named after the driver's pid, which the next sweep removes with the runs' own."""
    spec_path = tmp_path / "killme.toml"
    spec_path.write_text(SPEC)
    db = tmp_path / "results.sqlite"
    tmp = Path(tempfile.mkdtemp(prefix="t", dir="/tmp"))  # short: the forkserver's socket path must fit AF_UNIX
    env = {**os.environ, "PYTHONPATH": SRC, "TMPDIR": str(tmp)}
    argv = [sys.executable, "-m", "llmtamp.cli", "sweep", str(spec_path), "--db", str(db), "--no-progress"]
    for _ in range(2):
        proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        kill_when(proc, db, rows=count_rows(db) + 1)
        assert_no_live_runs(db)
    assert any(tmp.iterdir())  # what the killed drivers left
    assert subprocess.run(argv, env=env, capture_output=True, timeout=120).returncode == 0
    assert sorted(p.name for p in tmp.iterdir()) == []
    tmp.rmdir()
