"""How one run wires LLM components into the engine: the `LlmContext` the factory builds and the lifecycle uses.

`llm_planners.factory.open_context(spec, artifacts, deadline)` opens the run's model (or takes the injected
`spec.llm_model`) into an LlmContext, which the lifecycle holds before anything else is built, so a set-up that
fails still reports its counters; `factory.wire(ctx, planner_id, domain, spec, deadline, planners)` then builds
the components the planner's identity asks for into it:

- `task_planner`: replaces Fast Downward (components pddl, pddl+poses, integrated); a TaskPlanner whose
  `attach(state)` sees the RunState (object table, optimistic origins, instances) and whose
  `feedback(text)` hears refinement failures;
- `stream_overrides`: stream name -> StreamFn replacing engineered samplers (poses, and integrated's
  proposal-fed samplers);
- `problem`, `stream_info`: a replacement PDDLStreamProblem and its priors (MODEL design: the LLM's own
  abstraction);
- `fill(record)` writes the LLM counters (failures by kind, tokens per role, llm_calls, llm_time_s,
  quota_wait_s, cost) into the RunRecord, never its outcome; `close()` closes the components, saves the
  transcripts into the artifacts directory and closes the model if the run opened it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from llmtamp.llm.types import ChatModel
from llmtamp.planners.base import TaskPlanner
from llmtamp.records import LLM_EVENTS, MODEL_FAILURES, PDDL_FAILURES, SAMPLING_FAILURES, RunRecord

log = logging.getLogger(__name__)


class FailureCounters:
    """The run record's PDDL, sampling and MODEL failure counters and LLM event counts, shared by all
    components of a run."""

    def __init__(self) -> None:
        self.pddl = {k: 0 for k in PDDL_FAILURES}
        self.sampling = {k: 0 for k in SAMPLING_FAILURES}
        self.model = {k: 0 for k in MODEL_FAILURES}
        self.events = {k: 0 for k in LLM_EVENTS}

    def __repr__(self) -> str:
        """The counts that are not zero, by table, e.g. `FailureCounters(pddl: goal=1; sampling: collision=2)`;
        `FailureCounters(no failures)` when every count is zero."""
        parts = []
        for table, counts in (("pddl", self.pddl), ("sampling", self.sampling), ("model", self.model),
                              ("events", self.events)):
            nonzero = [f"{k}={v}" for k, v in counts.items() if v]
            if nonzero:
                parts.append(f"{table}: {' '.join(nonzero)}")
        return f"FailureCounters({'; '.join(parts) or 'no failures'})"

    def pddl_failure(self, kind: str, n: int = 1) -> None:
        if kind not in self.pddl:
            raise ValueError(f"unknown PDDL failure kind {kind!r}")
        self.pddl[kind] += n

    def sampling_failure(self, kind: str, n: int = 1) -> None:
        if kind not in self.sampling:
            raise ValueError(f"unknown sampling failure kind {kind!r}")
        self.sampling[kind] += n

    def model_failure(self, kind: str, n: int = 1) -> None:
        if kind not in self.model:
            raise ValueError(f"unknown MODEL failure kind {kind!r}")
        self.model[kind] += n

    def llm_count(self, kind: str, n: int = 1) -> None:
        if kind not in self.events:
            raise ValueError(f"unknown LLM event {kind!r}")
        self.events[kind] += n

    def fill(self, record: RunRecord) -> None:
        for prefix, table in (("pddl_fail_", self.pddl), ("sample_fail_", self.sampling),
                              ("model_fail_", self.model), ("llm_", self.events)):
            for k, v in table.items():
                record.counters[prefix + k] = v


@dataclass
class LlmContext:
    model: ChatModel
    owns_model: bool  # opened for this run (closed with it), not injected by the caller
    counters: FailureCounters = field(default_factory=FailureCounters)
    artifacts: Path | None = None
    task_planner: TaskPlanner | None = None
    stream_overrides: dict[str, Any] = field(default_factory=dict)
    problem: Any | None = None
    stream_info: dict | None = None

    def fill(self, record: RunRecord) -> None:
        """The LLM counters of the run so far (called on every heartbeat and once at the end)."""
        self.counters.fill(record)
        self.model.ledger.fill(record)

    def close(self) -> None:
        if self.task_planner is not None:
            self.task_planner.close()
        if self.artifacts is not None:
            try:
                self.model.save_transcripts(self.artifacts / "transcripts")
            except OSError as exc:
                log.warning("could not save transcripts: %s", exc)
        if self.owns_model:
            self.model.close()
