"""From a run table to the paper's tables: success, runtime, pairwise tests, letters, failure reasons, metrics.

Comparisons happen within a *group* = (domain, LLM model). The engineered baselines are recorded with
model "none"; they join every LLM model's group of their domain (as in the paper, where each model's
chart shows the no-LLM planners too). A domain with no LLM model has one group, model "none".
"""

from __future__ import annotations

import logging
import statistics
from dataclasses import dataclass, field
from itertools import combinations
from typing import TypeVar

from llmtamp.analysis.cld import compact_letters, letters_text
from llmtamp.analysis.load import RunTable
from llmtamp.analysis.stats import holm, mcnemar_exact, wilcoxon_paired, wilson_interval
from llmtamp.errors import ConfigError
from llmtamp.identity import BASES, DOMAIN_FAMILIES, LLM_COMPONENTS, MODES, DomainId, PlannerId
from llmtamp.records import (
    MODEL_FAILURES,
    OUTCOMES,
    PDDL_FAILURES,
    SAMPLING_FAILURES,
    TOKEN_KINDS,
    TOKEN_ROLES,
    RunRecord,
)

log = logging.getLogger(__name__)

NO_MODEL = "none"
# Models whose runs are an integration check, not results: the embedded SmolLM2-135M ships so that every LLM code
# path runs offline, and writes coherent text, not plans. Their runs are listed apart and left out of every
# comparison, note and figure (a study of such a model proper names its GGUF file as local:/path/model.gguf).
INTEGRATION_CHECK_MODELS = {"local:smollm2-135m": "the embedded SmolLM2-135M (llama.cpp)"}
ALPHA = 0.05
MIN_SUCCESS_FOR_TIME = 0.30


@dataclass(frozen=True)
class Group:
    domain: str
    model: str

    @property
    def label(self) -> str:
        if self.model.startswith("sim:"):
            return f"SIMULATED LLM {self.model}"  # llmtamp.sim: never to be read as a real model's result
        return "no LLM" if self.model == NO_MODEL else self.model


@dataclass
class SuccessRow:
    domain: str
    model: str
    planner: str
    n: int
    solved: int
    rate: float
    ci: tuple[float, float]
    letters: str = ""


@dataclass
class TimeRow:
    domain: str
    model: str
    planner: str
    n_solved: int
    mean_s: float | None
    median_s: float | None
    in_test: bool
    letters: str = ""  # empty when not in the test (the figure shows — or ×)


@dataclass
class PairTest:
    metric: str  # "success" | "time"
    domain: str
    model: str
    a: str
    b: str
    n_paired: int  # success: seeds both ran; time: seeds both solved
    a_better: int  # success: only a solved; time: a faster
    b_better: int
    statistic: float  # success: min(n10, n01); time: Wilcoxon min(W+, W-)
    p_raw: float
    p_holm: float = 1.0
    significant: bool = False


@dataclass
class FailureRow:
    domain: str
    model: str
    planner: str
    n: int
    fractions: dict[str, float]  # outcome -> share of the planner's runs, for every outcome in OUTCOMES


# Heatmap metrics: name -> (title, log colour scale, source columns). Mean per run. The definitions are the
# paper's (results_analyzer.py heatmap_plots; docs/PROTOCOL.md "Counters"): PDDL failures are invalid actions,
# unsatisfied preconditions and unsatisfied goals (no-plan answers apart); sampling failures are the local
# failures of LLM values (refusals and format errors included) plus the refinement failures told to the LLM
# (the reference's num_backtracking_failures); the engine's own backtracking is a metric of its own.
METRICS = {
    "pddl_failures": ("PDDL failures", False, tuple(f"pddl_fail_{k}" for k in PDDL_FAILURES if k != "no_plan")),
    "no_plan_answers": ("No-plan answers", False, ("pddl_fail_no_plan",)),
    "sampling_failures": (
        "Sampling failures",
        False,
        tuple(f"sample_fail_{k}" for k in SAMPLING_FAILURES) + ("llm_backtracking_feedback",),
    ),
    "model_failures": ("MODEL failures", False, tuple(f"model_fail_{k}" for k in MODEL_FAILURES)),
    "integrated_values_used": ("INTEGRATED values used", False, ("llm_integrated_values_used",)),
    "engine_backtracking": ("Engine backtracking failures", True, ("backtrack_failures",)),
    "samples_used": ("Samples used", True, ("samples_used",)),
    "tokens": ("Tokens used (runs ended by token limits excluded)", False,
               tuple(f"tokens_{r}_{k}" for r in TOKEN_ROLES for k in TOKEN_KINDS)),
    "flops": ("~FLOPs used", True, ("flops_estimate",)),
}
# What "~FLOPs" counts (llmtamp.metrics), said wherever the numbers are shown (Usage tables, the heatmap)
FLOPS_NOTE = ("~FLOPs is the paper's approximation, not a measurement: for LLM planners 2 x tokens x 1e10 (1e10 "
              "active parameters assumed for every model, so on the simulated LLM or SmolLM2 it is a token count in "
              "FLOP units, not the compute of the model that answered); for engineered planners the run's CPU "
              "seconds x 5e10 (one core's peak rate, a ceiling).")
FLOPS_SHORT = "~FLOPs: LLM planners 2 x tokens x 1e10, engineered planners CPU s x 5e10 (estimates, not measured)"
# Metrics an older store (schema_version < 3) cannot give under the paper's definitions: its samples_used
# counted every stream output, and it has no MODEL / INTEGRATED / refinement-feedback counters.
NOT_IN_OLD_STORES = ("samples_used", "model_failures", "integrated_values_used")


@dataclass
class MetricRow:
    domain: str
    model: str
    planner: str
    values: dict[str, float | None]  # metric -> mean per run (None: no run counts, e.g. only token-limit runs)


_Row = TypeVar("_Row", SuccessRow, TimeRow, FailureRow, MetricRow)


@dataclass
class Analysis:
    table: RunTable
    groups: list[Group]
    runs: dict[Group, dict[str, dict[int, RunRecord]]]  # group -> planner -> seed -> run
    success: list[SuccessRow] = field(default_factory=list)
    time: list[TimeRow] = field(default_factory=list)
    pairs: list[PairTest] = field(default_factory=list)
    failures: list[FailureRow] = field(default_factory=list)
    metrics: list[MetricRow] = field(default_factory=list)
    available_metrics: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    checks: list[RunRecord] = field(default_factory=list)  # runs of INTEGRATION_CHECK_MODELS, not compared
    alpha: float = ALPHA
    min_success: float = MIN_SUCCESS_FOR_TIME

    def planners(self, group: Group) -> list[str]:
        return list(self.runs[group])

    def domains(self) -> list[str]:
        return list(dict.fromkeys(g.domain for g in self.groups))

    def models(self) -> list[str]:
        return sorted({g.model for g in self.groups}, key=lambda m: (m == NO_MODEL, m))

    def find(self, rows: list[_Row], group: Group, planner: str) -> _Row | None:
        for row in rows:
            if row.domain == group.domain and row.model == group.model and row.planner == planner:
                return row
        return None

    def row(self, rows: list[_Row], group: Group, planner: str) -> _Row:
        """`find` for a planner the group ran: every planner of `planners(group)` has a row in each table."""
        found = self.find(rows, group, planner)
        if found is None:
            raise KeyError(f"no row for {planner} in {group.domain} / {group.model}")
        return found

    def group_pairs(self, group: Group, metric: str) -> list[PairTest]:
        return [p for p in self.pairs if p.metric == metric and p.domain == group.domain and p.model == group.model]


def planner_sort_key(name: str) -> tuple:
    """Paper order: base, then no LLM / DIRECT / THINKING, then component (a variant `P@V` right after P);
    unknown names last."""
    try:
        pid = PlannerId.parse(name.split("@", 1)[0])
    except ConfigError:
        return (1, 0, 0, 0, name)
    mode = 0 if not pid.uses_llm else 1 + MODES.index(pid.mode)
    return (0, BASES.index(pid.base), mode, LLM_COMPONENTS.index(pid.llm), name)


def domain_sort_key(name: str) -> tuple:
    try:
        did = DomainId.parse(name)
    except ConfigError:
        return (1, 0, name)
    return (0, DOMAIN_FAMILIES.index(did.family), did.k, name)


def analyze(table: RunTable, *, alpha: float = ALPHA, min_success: float = MIN_SUCCESS_FOR_TIME) -> Analysis:
    """Every table and test of the report, computed from the run table."""
    if not 0 < alpha < 1 or not 0 <= min_success <= 1:
        raise ConfigError(f"alpha must be in (0, 1) and min_success in [0, 1] (got {alpha}, {min_success})")
    checks = [r for r in table.records if r.model in INTEGRATION_CHECK_MODELS]
    runs = _group_runs([r for r in table.records if r.model not in INTEGRATION_CHECK_MODELS])
    result = Analysis(table, list(runs), runs, alpha=alpha, min_success=min_success, checks=checks)
    result.available_metrics = [m for m, (_, _, cols) in METRICS.items() if any(c in table.present for c in cols)]
    for name in table.missing():
        log.debug("column %s missing from %s: counted as 0", name, table.source)
    skipped = [METRICS[m][0] for m in METRICS if m not in result.available_metrics]
    old = sorted({r.schema_version for r in table.records if r.schema_version < 3})
    if old:
        result.notes.append(f"runs from stores of schema version {', '.join(map(str, old))} are read with the paper's "
                            f"counter definitions where possible; {', '.join(METRICS[m][0] for m in NOT_IN_OLD_STORES)} "
                            "are not available for them")
    if table.missing():
        result.notes.append(f"columns missing from the source (counted as 0): {', '.join(table.missing())}")
    if skipped:
        result.notes.append(f"figures skipped for lack of data columns: {', '.join(skipped)}")
    for group, by_planner in runs.items():
        seed_sets = {frozenset(s) for s in by_planner.values()}
        if len(seed_sets) > 1:
            result.notes.append(f"{group.domain} / {group.label}: planners ran different seeds; "
                                f"each pair is tested on the seeds both ran")
        _success(result, group, by_planner)
        _time(result, group, by_planner)
        _failures(result, group, by_planner)
        _metrics(result, group, by_planner)
    return result


def _group_runs(records: list[RunRecord]) -> dict[Group, dict[str, dict[int, RunRecord]]]:
    by_domain: dict[str, list[RunRecord]] = {}
    for r in records:
        by_domain.setdefault(r.domain, []).append(r)
    out: dict[Group, dict[str, dict[int, RunRecord]]] = {}
    for domain in sorted(by_domain, key=domain_sort_key):
        rows = by_domain[domain]
        models = sorted({r.model for r in rows if r.model != NO_MODEL})
        for model in models or [NO_MODEL]:
            own = [r for r in rows if r.model == model]
            own_planners = {r.planner for r in own}
            shared = [r for r in rows if r.model == NO_MODEL and r.planner not in own_planners]
            by_planner: dict[str, dict[int, RunRecord]] = {}
            for r in sorted(own + shared, key=lambda r: (planner_sort_key(r.planner), r.seed)):
                by_planner.setdefault(r.planner, {})[r.seed] = r
            out[Group(domain, model)] = by_planner
    return out


def _holm_and_flag(tests: list[PairTest], alpha: float) -> None:
    for t, p in zip(tests, holm([t.p_raw for t in tests])):
        t.p_holm = p
        t.significant = p <= alpha


def _success(result: Analysis, group: Group, by_planner: dict[str, dict[int, RunRecord]]) -> None:
    rows = []
    for planner, seeds in by_planner.items():
        solved = sum(r.outcome == "solved" for r in seeds.values())
        rows.append(SuccessRow(group.domain, group.model, planner, len(seeds), solved, solved / len(seeds),
                               wilson_interval(solved, len(seeds))))
    tests = []
    for a, b in combinations(by_planner, 2):
        common = sorted(set(by_planner[a]) & set(by_planner[b]))
        res = mcnemar_exact([by_planner[a][s].outcome == "solved" for s in common],
                            [by_planner[b][s].outcome == "solved" for s in common])
        tests.append(PairTest("success", group.domain, group.model, a, b, len(common), res.a_only, res.b_only,
                              res.statistic, res.p_value))
    _holm_and_flag(tests, result.alpha)
    ranked = [r.planner for r in sorted(rows, key=lambda r: -r.rate)]  # stable: ties keep paper order
    letters = compact_letters(ranked, [(t.a, t.b) for t in tests if t.significant])
    for row in rows:
        row.letters = letters_text(letters[row.planner])
    result.success += rows
    result.pairs += tests


def _time(result: Analysis, group: Group, by_planner: dict[str, dict[int, RunRecord]]) -> None:
    rows = []
    for planner, seeds in by_planner.items():
        times = [r.run_time_s for r in seeds.values() if r.outcome == "solved"]
        rate = len(times) / len(seeds)
        rows.append(TimeRow(group.domain, group.model, planner, len(times),
                            statistics.fmean(times) if times else None,
                            statistics.median(times) if times else None,
                            bool(times) and rate >= result.min_success - 1e-12))
    tested = [r.planner for r in rows if r.in_test]
    tests = []
    for a, b in combinations(tested, 2):
        joint = sorted(s for s in set(by_planner[a]) & set(by_planner[b])
                       if by_planner[a][s].outcome == "solved" and by_planner[b][s].outcome == "solved")
        res = wilcoxon_paired([by_planner[a][s].run_time_s for s in joint],
                              [by_planner[b][s].run_time_s for s in joint])
        tests.append(PairTest("time", group.domain, group.model, a, b, len(joint), res.a_lower, res.b_lower,
                              res.statistic, res.p_value))
    _holm_and_flag(tests, result.alpha)
    ranked = [r.planner for r in sorted((r for r in rows if r.in_test), key=lambda r: r.mean_s or 0.0)]
    letters = compact_letters(ranked, [(t.a, t.b) for t in tests if t.significant])
    for row in rows:
        row.letters = letters_text(letters[row.planner]) if row.in_test else ""
    result.time += rows
    result.pairs += tests


def _failures(result: Analysis, group: Group, by_planner: dict[str, dict[int, RunRecord]]) -> None:
    for planner, seeds in by_planner.items():
        n = len(seeds)
        fractions = {o: sum(r.outcome == o for r in seeds.values()) / n for o in OUTCOMES}
        result.failures.append(FailureRow(group.domain, group.model, planner, n, fractions))


def metric_value(run: RunRecord, metric: str) -> float | None:
    """One run's value of a heatmap metric; None where the run does not count (token-limit runs for tokens, old
    stores for metrics they cannot give under the paper's definitions)."""
    if metric == "tokens" and run.outcome == "token_limit":
        return None
    if run.schema_version < 3 and metric in NOT_IN_OLD_STORES:
        return None
    counters = paper_counters(run)
    total = 0.0
    for col in METRICS[metric][2]:
        total += counters[col] if col in counters else getattr(run, col)
    return total


def paper_counters(run: RunRecord) -> dict[str, int]:
    """The run's counters under the current definitions. Stores before schema 3 counted sampler refusals and
    MODEL refusals as PDDL `no_plan` and MODEL's unusable answers as sampling `format` failures: those are moved
    where the component makes the origin certain (POSES, MODEL); PDDL+POSES refusals cannot be told apart."""
    counters = dict(run.counters)
    if run.schema_version >= 3:
        return counters
    no_plan = counters.get("pddl_fail_no_plan", 0)
    if run.llm == "poses":
        counters["sample_fail_refused"], counters["pddl_fail_no_plan"] = no_plan, 0
    elif run.llm == "model":
        counters["model_fail_refused"], counters["pddl_fail_no_plan"] = no_plan, 0
        counters["model_fail_format"], counters["sample_fail_format"] = counters.get("sample_fail_format", 0), 0
    return counters


def _metrics(result: Analysis, group: Group, by_planner: dict[str, dict[int, RunRecord]]) -> None:
    for planner, seeds in by_planner.items():
        values: dict[str, float | None] = {}
        for metric in result.available_metrics:
            per_run = [v for v in (metric_value(r, metric) for r in seeds.values()) if v is not None]
            values[metric] = statistics.fmean(per_run) if per_run else None
        result.metrics.append(MetricRow(group.domain, group.model, planner, values))
