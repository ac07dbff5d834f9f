"""Protocol settings: switches between the paper's experimental protocol and this project's improvements.

Each deviation from the paper/reference behaviour gets one named field here (owned by the paper-protocol
work, issue 11); the `paper` and `llmtamp` profiles in profiles.py choose their values.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ProtocolSettings:
    """No switches yet."""
