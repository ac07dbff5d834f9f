"""Fixtures shared by the harness tests: `store` sweeps the module's own `spec` fixture into a results store."""

from __future__ import annotations

import pytest

from llmtamp.cli import main


@pytest.fixture
def store(tmp_path, spec, capsys):
    db = tmp_path / "r.sqlite"
    assert main(["sweep", str(spec), "--db", str(db), "--no-progress"]) == 0
    capsys.readouterr()
    return db
