"""benchmarks/reference_integrated_refinement.py from outside: a path that is no git mirror of the reference is a
clear error (exit 2, nothing written), not a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "reference_integrated_refinement.py"


def test_a_path_that_is_no_mirror_is_a_clear_error(tmp_path):
    out = tmp_path / "counts.csv"
    env = {**os.environ, "GIT_CEILING_DIRECTORIES": str(tmp_path.parent)}  # no repository above tmp_path counts
    for mirror in (tmp_path / "missing", tmp_path):  # absent, and a directory that is no git repository
        done = subprocess.run([sys.executable, str(SCRIPT), "--mirror", str(mirror), "--out", str(out)],
                              capture_output=True, text=True, cwd=tmp_path, timeout=60, env=env)
        assert done.returncode == 2, done.stderr
        assert "is not a readable git mirror" in done.stderr and "Traceback" not in done.stderr
        assert not out.exists()
