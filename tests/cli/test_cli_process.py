"""The command line as a fresh process sees it: `python -m llmtamp`, and output into a pipe nobody reads."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[2] / "src")
ENV = dict(os.environ, PYTHONPATH=SRC)


def test_python_dash_m_llmtamp_runs_the_command_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "llmtamp", "planners"], cwd=tmp_path, env=ENV,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "adaptive" in proc.stdout.split()


def _into_a_closed_pipe(*argv: str) -> subprocess.CompletedProcess:
    """Run with stdout a pipe whose read end is closed before the process starts: every write fails (EPIPE)."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run([sys.executable, "-m", "llmtamp.cli", *argv], stdout=write_end, stderr=subprocess.PIPE,
                              env=ENV, text=True, timeout=120)
    finally:
        os.close(write_end)


def test_a_closed_output_pipe_ends_the_command_quietly_with_the_sigpipe_code():
    """`llmtamp planners | head -1` once said `error: Broken pipe` and exited 2 (or, when the write happened at
    exit, Python's "Exception ignored ... BrokenPipeError" and 120)."""
    for argv in (["planners"], ["planners", "--json"]):
        proc = _into_a_closed_pipe(*argv)
        assert proc.returncode == 141, (argv, proc.returncode, proc.stderr)
        assert proc.stderr == "", (argv, proc.stderr)


EMPTY_PATHS = [
    ["plan", "", "p.pddl"], ["validate", "d.pddl", "p.pddl", ""], ["show", "blocked", "--out", ""],
    ["solve", "blocked", "--out", ""], ["solve", "blocked", "--cache", ""], ["status", ""], ["export", "", "--csv", "x"],
    ["export", "s.sqlite", "--csv", ""], ["sweep", "s.toml", "--db", ""], ["study", "s.toml", "--out", ""],
    ["report", "", "--out", "r"], ["compare", "", "a", "b"], ["estimate", "", "--model", "openai:gpt-5-mini"],
    ["llm", "ask", "--model", "scripted:a.json", "--cache", "", "hi"],
]


def test_an_empty_path_argument_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    """`Path('')` is '.': `show --out ''` drew into the current folder, `solve --out ''`/`--cache ''` silently
    meant none, `status ''` said "results store . is a directory", `compare ''` ".: no such file"."""
    from llmtamp.cli import main

    monkeypatch.chdir(tmp_path)
    for argv in EMPTY_PATHS:
        try:
            main(argv)
        except SystemExit as exc:
            code = exc.code
        else:
            code = None
        err = capsys.readouterr().err
        assert code == 2 and "empty path" in err, (argv, code, err)
    assert list(tmp_path.iterdir()) == []


def test_an_empty_listening_address_is_refused_not_taken_as_every_interface(capsys):
    from llmtamp.cli import main

    try:
        main(["sim-server", "--host", "", "--port", "0"])
    except SystemExit as exc:
        assert exc.code == 2
    else:
        raise AssertionError("sim-server --host '' started a server")
    assert "empty address" in capsys.readouterr().err


def test_an_output_folder_that_is_a_file_is_named_as_such(tmp_path, capsys):
    """`show blocked --out FILE` said "FILE: File exists" (mkdir's FileExistsError)."""
    from llmtamp.cli import main

    taken = tmp_path / "taken.txt"
    taken.write_text("mine\n")
    for argv in (["show", "blocked", "--out", str(taken)], ["solve", "blocked", "--time-limit", "1", "--out", str(taken)]):
        assert main(argv) == 2
        assert capsys.readouterr().err == f"error: {taken}: not a folder\n"
    assert taken.read_text() == "mine\n"
