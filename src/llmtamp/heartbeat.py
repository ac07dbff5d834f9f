"""Heartbeats: how a run tells the harness the counters it has reached so far.

A run that hits its hard limit is killed, so it cannot return its record. To still report a
`timeout` with the counters it had reached (planner calls, tokens, failures ...), the run function
calls `Heartbeat.for_spec(spec).beat(record)` now and then; each beat atomically replaces a small
JSON file that the supervising process reads after the kill. Beats are throttled, so calling it on
every iteration is cheap. Outside the harness (no `RunSpec.heartbeat_path`) it does nothing.
"""

from __future__ import annotations

import json
import os
import resource
import time
from pathlib import Path

from llmtamp.records import RunRecord, RunSpec

class Heartbeat:
    """Throttled writer of a run's partial record (one per run, owned by the run function)."""

    def __init__(self, path: str | Path | None, min_interval_s: float = 0.25):
        self.path = Path(path) if path else None
        self.min_interval_s = min_interval_s
        self._last = 0.0

    @classmethod
    def for_spec(cls, spec: RunSpec, min_interval_s: float = 0.25) -> "Heartbeat":
        return cls(spec.heartbeat_path, min_interval_s)

    def beat(self, record: RunRecord, force: bool = False) -> None:
        """Publish the counters of `record` (skipped if the last beat was under min_interval_s ago)."""
        if self.path is None:
            return
        now = time.monotonic()
        if not force and now - self._last < self.min_interval_s:
            return
        self._last = now
        row = record.to_row()
        usage = resource.getrusage(resource.RUSAGE_SELF)
        row["cpu_time_s"] = max(row["cpu_time_s"], usage.ru_utime + usage.ru_stime)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps(row))
        os.replace(tmp, self.path)


def read_heartbeat(path: str | Path) -> RunRecord | None:
    """The last published partial record, or None if the run never beat (or the file is unreadable)."""
    try:
        row = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    try:
        return RunRecord.from_row(row)
    except (TypeError, ValueError):
        return None
