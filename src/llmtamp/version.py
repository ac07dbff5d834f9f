"""The code version stamped on every run record: package version plus the git commit of the checkout."""

from __future__ import annotations

import functools
import os

__version__ = "0.1.0"  # the package's version (`llmtamp.__version__`), kept here so this module imports nothing above
ENV = "LLMTAMP_CODE_VERSION"  # set by the harness once, so run processes need not ask git each


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """`0.1.0+<commit>[-dirty]`, or the bare package version outside a git checkout."""
    import subprocess  # here, not at the top: `import llmtamp` imports this module and stays cheap
    from pathlib import Path

    known = os.environ.get(ENV)
    if known:
        return known
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--exclude", "*"],
            cwd=Path(__file__).parent, capture_output=True, text=True, timeout=5,
        )
        rev = out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        rev = ""
    return f"{__version__}+{rev}" if rev else __version__
