"""Live progress of one solve: a line per engine iteration, as PDDLStream's examples print, and a heartbeat.

`ProgressLines` is a `progress` callback for `llmtamp.solve(problem, progress=...)` and for
`llmtamp.runs.execute(spec, on_progress=...)` (what `llmtamp solve -v` uses). The engine calls it after every
planner call and every slow stream call; it writes one line when the iteration number has moved on:

    Iteration: 3 | Complexity: 2 | Skeletons: 1 | Planner calls: 3 | Stream calls: 12 | LLM calls: 2 | Tokens: 3,456 | Elapsed: 1.23 s

(the LLM columns only when the run has an LLM). Used as a context manager it also starts a heartbeat: a line
whenever nothing was written for `heartbeat_s` seconds, so a long LLM call (a local model reading a prompt,
a provider's rate limit) does not look like a hang. Lines go to stderr by default, so `--json` stays clean.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import IO, Any, Callable


class ProgressLines:
    """One line per engine iteration, plus a heartbeat line while nothing moves (inside `with`)."""

    def __init__(self, stream: IO[str] | None = None, heartbeat_s: float = 10.0, uses_llm: bool = False,
                 clock: Callable[[], float] = time.monotonic):
        self._stream = stream  # None: sys.stderr at the time of writing (pytest's capture replaces it)
        self.heartbeat_s = heartbeat_s
        self.uses_llm = uses_llm
        self._clock = clock
        self._start = clock()
        self._last_line = self._updated = self._start
        self._iteration = 0
        self._stats: dict[str, Any] = {}
        self._record: Any = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __call__(self, stats: Any, record: Any = None) -> None:
        """The engine's progress callback: `stats` is its Stats (or their dict), `record` the run's partial
        RunRecord when the harness's lifecycle calls (its LLM counters and run time are then shown)."""
        s = stats if isinstance(stats, dict) else stats.as_dict()
        with self._lock:
            self._stats, self._record, self._updated = s, record, self._clock()
            if int(s.get("iterations", 0)) != self._iteration:
                self._iteration = int(s.get("iterations", 0))
                self._write(self.line())

    def line(self) -> str:
        s, record = self._stats, self._record
        parts = [f"Iteration: {s.get('iterations', 0)}", f"Complexity: {s.get('complexity', 0)}",
                 f"Skeletons: {s.get('skeletons', 0)}", f"Planner calls: {s.get('planner_calls', 0)}",
                 f"Stream calls: {s.get('stream_evaluations', 0)}"]
        if self.uses_llm and record is not None:
            parts += [f"LLM calls: {record.llm_calls}", f"Tokens: {_tokens(record):,}"]
        return " | ".join(parts + [f"Elapsed: {self._elapsed():.2f} s"])

    def done(self, record: Any) -> None:
        """The totals of a finished run (its RunRecord): what the last iteration line cannot show yet."""
        parts = [f"Done: {record.outcome}", f"Iterations: {record.iterations}", f"Planner calls: {record.planner_calls}",
                 f"Stream calls: {record.stream_evaluations}"]
        if self.uses_llm:
            parts += [f"LLM calls: {record.llm_calls}", f"Tokens: {_tokens(record):,}"]
        with self._lock:
            self._write(" | ".join(parts + [f"Elapsed: {record.run_time_s:.2f} s"]))

    def tick(self) -> None:
        """Write a heartbeat line if nothing was written for heartbeat_s (the heartbeat thread calls this)."""
        with self._lock:
            quiet = self._clock() - self._last_line
            if quiet < self.heartbeat_s:
                return
            where = f"in iteration {self._iteration}" if self._iteration else "before the first iteration"
            llm = ""
            if self.uses_llm and self._record is not None:
                llm = f"; LLM calls so far: {self._record.llm_calls} (an LLM call may be in progress)"
            self._write(f"... still working {where}: {quiet:.0f} s without a new iteration, "
                        f"elapsed {self._elapsed():.1f} s{llm}")

    def _elapsed(self) -> float:
        """The run's planning time at the last update (the record's clock, when given) plus the time since."""
        run_time = getattr(self._record, "run_time_s", 0.0)
        at_update = float(run_time) if run_time else self._updated - self._start
        return at_update + self._clock() - self._updated

    def _write(self, text: str) -> None:
        stream = self._stream or sys.stderr
        print(text, file=stream, flush=True)
        self._last_line = self._clock()

    def __enter__(self) -> "ProgressLines":
        self._stop.clear()
        self._thread = threading.Thread(target=self._beat, name="progress-heartbeat", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def _beat(self) -> None:
        while not self._stop.wait(min(1.0, self.heartbeat_s)):
            self.tick()


def _tokens(record: Any) -> int:
    return sum(v for k, v in record.counters.items() if k.startswith("tokens_"))
