"""The run record (DESIGN.md): one row per run, every counter present and zero when unused.

Shared by the solver (which fills it), the harness (which stores it) and the analysis (which reads it).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

from llmtamp.identity import DomainId, PlannerId
from llmtamp.settings import RunSettings
from llmtamp.vocabulary import Outcome, Role, names

if TYPE_CHECKING:
    from llmtamp.llm.types import ChatModel

# 1: the first release. 2: the run's profile and settings are stored. 3: the paper's counter definitions
# (docs/PROTOCOL.md): sampler refusals are sampling failures (`sample_fail_refused`), MODEL has counters of its
# own, INTEGRATED counts the LLM values used and rejected, refinement feedback to the LLM is counted,
# `samples_used` counts pose and configuration samples only (the reference's num_samples_used), and the outcome
# `invalid_abstraction` exists. 4: the run's `clock` (llm.clock: `virtual` runs counted simulated LLM latency
# without waiting it; stores before the column ran on the wall clock, `real`). The analysis reads stores of every
# version (analysis/load.py).
SCHEMA_VERSION = 4
OUTCOMES = names(Outcome)
TOKEN_ROLES = names(Role)
TOKEN_KINDS = ("input", "thinking", "output")
PDDL_FAILURES = ("invalid_action", "precondition", "goal", "no_plan")
SAMPLING_FAILURES = (
    "collision",
    "not_stable",
    "out_of_bounds",
    "not_visible",
    "out_of_range",
    "not_reachable",
    "not_optimistic",
    "format",
    "no_samples",
    "refused",
)
MODEL_FAILURES = ("refused", "format", "probe", "conditional_effects")
# LLM events that are not failures of an answer: refinement-failure texts given to the planner (the reference's
# num_backtracking_failures), INTEGRATED values that bound a '#' object / were rejected by the local checks, and
# values the engineered sampler gave for '#' objects an accepted INTEGRATED answer left out
LLM_EVENTS = ("backtracking_feedback", "integrated_values_used", "integrated_values_rejected",
              "integrated_values_engineered")


def _counter_fields() -> list[str]:
    names = [f"pddl_fail_{k}" for k in PDDL_FAILURES]
    names += [f"sample_fail_{k}" for k in SAMPLING_FAILURES]
    names += [f"model_fail_{k}" for k in MODEL_FAILURES]
    names += [f"llm_{k}" for k in LLM_EVENTS]
    names += [f"tokens_{r}_{k}" for r in TOKEN_ROLES for k in TOKEN_KINDS]
    return names


COUNTER_FIELDS = tuple(_counter_fields())


class RunKey(NamedTuple):
    """The one identity of a run in a store: a sweep resumes by it, status, export and the analysis pair by it.

    `planner` is the label (`PLANNER@VARIANT` for a variant grid's runs), `domain` the canonical name."""

    planner: str
    domain: str
    model: str
    seed: int


@dataclass
class RunRecord:
    """One finished run, as `execute` returns it and the results store keeps it: identity, outcome, times,
    every counter (`COUNTER_FIELDS`), the plan, the settings and the metrics (one row of `llmtamp export`)."""

    # identity
    run_id: str = ""
    sweep_id: str = ""
    planner: str = ""
    base: str = ""
    llm: str = "none"
    mode: str = "direct"
    model: str = "none"
    domain: str = ""
    k: int = 0
    seed: int = 0
    time_limit_s: float = 0.0
    code_version: str = ""
    schema_version: int = SCHEMA_VERSION  # see SCHEMA_VERSION; a store without the column is read as version 1
    # settings: the profile and every setting as JSON (RunSettings.as_flat_dict)
    profile: str = "llmtamp"
    settings_json: str = "{}"
    # outcome
    outcome: str = "error"
    error: str = ""
    # times (run_time_s is wall time including LLM latency: the paper's measure; on the virtual clock the
    # simulated latency counts in place of the wait, see `clock`)
    clock: str = "real"  # the run's clock: real, or virtual (RunSpec.clock)
    run_time_s: float = 0.0
    search_time_s: float = 0.0
    sampling_time_s: float = 0.0
    llm_time_s: float = 0.0
    quota_wait_s: float = 0.0
    cpu_time_s: float = 0.0
    # plan
    plan_length: int = 0
    plan_cost: float | None = None
    plan_json: str = "[]"
    valid: bool = False
    # search
    planner_calls: int = 0
    iterations: int = 0
    stream_evaluations: int = 0
    samples_used: int = 0  # pose and configuration samples produced (LLM or engineered), as the reference counts
    backtrack_failures: int = 0  # the engine's own backtracking, apart from the LLM's sampling failures
    llm_calls: int = 0
    # failure and token counters (see COUNTER_FIELDS), stored flat for SQL/CSV friendliness
    counters: dict[str, int] = field(default_factory=dict)
    # cost metrics
    flops_estimate: float = 0.0
    cost_usd: float | None = None

    def to_row(self) -> dict[str, Any]:
        """Flat dict with every counter column present (zero when unused)."""
        row = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "counters"}
        for name in COUNTER_FIELDS:
            row[name] = int(self.counters.get(name, 0))
        unknown = set(self.counters) - set(COUNTER_FIELDS)
        if unknown:
            raise ValueError(f"unknown counters: {sorted(unknown)}")
        return row

    @classmethod
    def from_row(cls, row: dict[str, Any]) -> "RunRecord":
        names = {f.name for f in dataclasses.fields(cls)} - {"counters"}
        rec = cls(**{k: v for k, v in row.items() if k in names})
        rec.counters = {k: int(row.get(k) or 0) for k in COUNTER_FIELDS}
        rec.valid = bool(rec.valid)
        return rec

    def key(self) -> RunKey:
        """The run's key (RunKey), as the store and the analysis know it."""
        return RunKey(self.planner, self.domain, self.model, self.seed)

    def plan(self) -> list[str]:
        return json.loads(self.plan_json or "[]")

    def settings(self) -> RunSettings:
        """The run's settings, read back from the record."""
        return RunSettings.from_flat_dict(json.loads(self.settings_json or "{}"), self.profile)


def columns() -> list[str]:
    """Column order of the store and of exports."""
    return list(RunRecord().to_row().keys())


@dataclass(frozen=True)
class QuotaShare:
    """The arguments of one llmtamp.llm.ratelimit.SharedTokenBucket, shared by every run under a provider quota."""

    quota: str
    tokens_per_minute: int
    state_path: str = ""  # set by the sweep driver: next to the results store


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs; the harness builds these from a sweep spec, `llmtamp solve` from its flags.

    `planner` and `domain` are parsed identities: the CLI and the sweep spec parse the user's names where they
    enter, and the Python API may pass the names (`RunSpec("adaptive", "packing-3", 0)`), parsed here, once.
    `settings` hold every engine and LLM parameter. `options` is free-form input for custom run functions
    (`run_fn` in a sweep); the built-in run reads none of it. `heartbeat_path`, `rate_limit` and `sim_url` are the
    harness's own wiring, `llm_model` a ready ChatModel that tests and embedders may inject instead of `model`.
    """

    planner: PlannerId
    domain: DomainId
    seed: int
    time_limit_s: float = 300.0
    model: str = "none"  # provider:model for LLM planners
    run_id: str = ""
    sweep_id: str = ""
    settings: RunSettings = field(default_factory=RunSettings)
    variant: str = ""  # a sweep grid's variant name (see label)
    cache_path: str | None = None  # LLM record/replay cache (SQLite); its mode is settings.llm.cache_mode
    artifacts_dir: str | None = None  # event log, transcripts, plan.json (and pictures when requested)
    memory_limit_mb: int | None = None
    pictures: bool = False
    options: dict[str, Any] = field(default_factory=dict)
    heartbeat_path: str | None = None
    rate_limit: QuotaShare | None = None
    sim_url: str | None = None  # the simulator serving a `sim:` model (llmtamp.sim); None: a private one
    llm_model: ChatModel | None = None

    def __post_init__(self) -> None:
        # the Python API's names enter here; the CLI and sweeps pass identities they parsed themselves
        if isinstance(self.planner, str):
            object.__setattr__(self, "planner", PlannerId.parse(self.planner))
        if isinstance(self.domain, str):
            object.__setattr__(self, "domain", DomainId.parse(self.domain))

    @property
    def clock(self) -> str:
        """The clock the run runs on: llm.clock for an LLM planner; planners without an LLM run on the wall clock."""
        return str(self.settings.llm.clock) if self.planner.uses_llm else "real"

    @property
    def label(self) -> str:
        """The planner as stored: `PLANNER@VARIANT` for a run of a sweep's variant grid (an ablation)."""
        return f"{self.planner.name}@{self.variant}" if self.variant else self.planner.name

    def key(self) -> RunKey:
        """The key of the record this spec's run stores (RunRecord.key()): one row per key."""
        return RunKey(self.label, self.domain.name, self.model, self.seed)

    def to_json(self) -> str:
        """The spec as JSON (names, settings flat, no injected model), as the store's `planned` table keeps it."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("settings", "llm_model")}
        data["planner"], data["domain"] = self.planner.name, self.domain.name
        data["rate_limit"] = dataclasses.asdict(self.rate_limit) if self.rate_limit else None
        data["profile"] = self.settings.profile
        data["settings"] = self.settings.as_flat_dict()
        return json.dumps(data, default=str)
