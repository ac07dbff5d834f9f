"""Run statistics and the JSONL event log of one solver run (per-run, never global)."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from llmtamp import timebase


@dataclass
class Stats:
    search_time_s: float = 0.0  # planner calls (task building included)
    sampling_time_s: float = 0.0  # inside stream callables
    planner_calls: int = 0
    iterations: int = 0
    stream_evaluations: int = 0
    samples_used: int = 0  # real output tuples produced by streams with outputs
    backtrack_failures: int = 0
    skeletons: int = 0
    refinements: int = 0  # plans on shared optimistic objects refined and planned again (optimistic.OptimisticLevels.refine)
    complexity: int = 0
    stream_errors: int = 0
    first_errors: dict = field(default_factory=dict)  # stream -> its first error message
    evaluations_by_stream: Counter = field(default_factory=Counter)
    successes_by_stream: Counter = field(default_factory=Counter)
    outputs_by_stream: Counter = field(default_factory=Counter)  # new output tuples per stream
    planner_outcomes: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict[str, Any]:
        out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in self.__dict__.items() if not isinstance(v, Counter)}
        out["evaluations_by_stream"] = dict(self.evaluations_by_stream)
        out["successes_by_stream"] = dict(self.successes_by_stream)
        out["outputs_by_stream"] = dict(self.outputs_by_stream)
        out["planner_outcomes"] = dict(self.planner_outcomes)
        return out


class EventLog:
    """Append-only JSON lines: iteration, planner call, stream call with result, failure, solution."""

    def __init__(self, path: str | Path | None = None, start: float | None = None):
        self.path = Path(path) if path else None
        self.start = start if start is not None else timebase.perf_counter()
        self._fh = open(self.path, "a", encoding="utf-8") if self.path else None
        self.counts: Counter = Counter()

    def emit(self, kind: str, **data: Any) -> None:
        self.counts[kind] += 1
        if self._fh is None:
            return
        record = {"t": round(timebase.perf_counter() - self.start, 6), "event": kind}
        record.update(data)
        self._fh.write(json.dumps(record, default=str) + "\n")
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
