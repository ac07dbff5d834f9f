"""Named profiles: dotted setting keys -> values applied before a run's own overrides.

`llmtamp` (the library and CLI default) is today's behaviour, i.e. every default; `paper` reproduces the
paper's protocol.
"""

from __future__ import annotations

from typing import Any

DEFAULT_PROFILE = "llmtamp"

PROFILES: dict[str, dict[str, Any]] = {
    "paper": {},
    "llmtamp": {},
}
