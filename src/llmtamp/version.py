"""The code version stamped on every run record: package version plus the git commit of the checkout."""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import llmtamp

ENV = "LLMTAMP_CODE_VERSION"  # set by the harness once, so run processes need not ask git each


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """`0.1.0+<commit>[-dirty]`, or the bare package version outside a git checkout."""
    known = os.environ.get(ENV)
    if known:
        return known
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--exclude", "*"],
            cwd=Path(llmtamp.__file__).parent, capture_output=True, text=True, timeout=5,
        )
        rev = out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        rev = ""
    return f"{llmtamp.__version__}+{rev}" if rev else llmtamp.__version__
