"""How one run wires LLM components into the engine (the contract between runs.execute and the planners).

`setup_llm_planner(planner, domain, spec, artifacts, deadline, setup=None)` opens the run's model (with the
spec's cache and token protocol), builds the components the planner name asks for, and returns an `LlmSetup`
(the caller's own `setup`, when given, which gets `fill`/`close` before any component is built):

- `task_planner`: replaces Fast Downward (components pddl, pddl+poses, integrated); it implements the
  TaskPlanner protocol and may define `attach(state)` (it then sees the RunState: object table, optimistic
  origins, instances) and `feedback(text)` (refinement failures reported by the algorithm);
- `stream_overrides`: stream name -> StreamFn replacing engineered samplers (poses, and integrated's
  proposal-fed samplers);
- `problem`: a replacement PDDLStreamProblem (MODEL design: the LLM's own abstraction);
- `stream_info`: replacement priors when `problem` is replaced;
- `fill(record)`: writes the LLM counters (failures by kind, tokens per role, llm_calls, llm_time_s,
  quota_wait_s) into the RunRecord; `close()` saves transcripts into the artifacts directory (chats also
  rewrite their transcript after every message, and the ledger appends `llm_calls.jsonl`, so a killed run
  keeps both).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from llmtamp.records import PDDL_FAILURES, SAMPLING_FAILURES, RunRecord


class FailureCounters:
    """The run record's PDDL and sampling failure counters, shared by all components of a run."""

    def __init__(self) -> None:
        self.pddl = {k: 0 for k in PDDL_FAILURES}
        self.sampling = {k: 0 for k in SAMPLING_FAILURES}

    def pddl_failure(self, kind: str, n: int = 1) -> None:
        if kind not in self.pddl:
            raise ValueError(f"unknown PDDL failure kind {kind!r}")
        self.pddl[kind] += n

    def sampling_failure(self, kind: str, n: int = 1) -> None:
        if kind not in self.sampling:
            raise ValueError(f"unknown sampling failure kind {kind!r}")
        self.sampling[kind] += n

    def fill(self, record: RunRecord) -> None:
        for k, v in self.pddl.items():
            record.counters[f"pddl_fail_{k}"] = v
        for k, v in self.sampling.items():
            record.counters[f"sample_fail_{k}"] = v


@dataclass
class LlmSetup:
    task_planner: Any | None = None
    stream_overrides: dict[str, Any] = field(default_factory=dict)
    problem: Any | None = None
    stream_info: dict | None = None
    fill: Callable[[RunRecord], None] = lambda record: None
    close: Callable[[], None] = lambda: None
    artifacts: Path | None = None
