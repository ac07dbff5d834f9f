"""`llmtamp estimate`: what a sweep will cost on a real provider, measured on a sample run against the simulator.

The sample runs `seeds` seeds of every configuration (planner label x domain: a variant grid's runs are one of
their own) of the spec through the ordinary sweep harness, with each LLM run's model replaced by the simulated
one (default: modest error rates, zero latency). Per configuration it reports the mean calls and tokens (input, thinking, output) per run, the
dollars of those tokens at the price of `--model` (the price table in `llmtamp.llm.accounting`), and the
wall time per run: the measured run time plus `latency_s` per call (the provider's answer time, which the
zero-latency simulator does not spend). Totals multiply by the spec's runs of that configuration for
`--model` (all its LLM runs when the spec does not name that model) and divide the time by the spec's workers.

What it cannot know: a real model's answer lengths and error rates (the simulator's are set by its name) and
the provider's tokenizer (the counts are SmolLM2's); quota waits are not modelled.

It lives in the harness, not in `sim/`: it drives sweeps, and the simulator sits below the harness.
"""

from __future__ import annotations

import math
import tempfile
from collections import defaultdict
from dataclasses import dataclass, replace
from pathlib import Path

from llmtamp.errors import ConfigError
from llmtamp.experiments.spec import SweepSpec
from llmtamp.llm.accounting import price_for
from llmtamp.llm.types import Usage
from llmtamp.records import TOKEN_ROLES, RunRecord
from llmtamp.sim.errormodel import ErrorModel, is_sim

DEFAULT_SIM = "sim:p_invalid=0.05,p_precondition=0.05,p_refuse=0.02,p_format=0.02,p_collide=0.1"


@dataclass
class ConfigEstimate:
    planner: str
    domain: str
    runs: int  # runs of this configuration in the spec (for the priced model)
    sampled: int
    solved: int
    calls: float  # means per run
    input: float
    thinking: float
    output: float
    wall_s: float
    dollars: float | None  # per run

    def total_dollars(self) -> float | None:
        return None if self.dollars is None else self.dollars * self.runs


@dataclass
class Estimate:
    model: str
    sim: str
    latency_s: float
    workers: int
    configs: list[ConfigEstimate]

    def totals(self) -> dict[str, float | None]:
        dollars = [c.total_dollars() for c in self.configs]
        return {
            "runs": sum(c.runs for c in self.configs),
            "calls": sum(c.calls * c.runs for c in self.configs),
            "input_tokens": sum(c.input * c.runs for c in self.configs),
            "thinking_tokens": sum(c.thinking * c.runs for c in self.configs),
            "output_tokens": sum(c.output * c.runs for c in self.configs),
            "dollars": None if any(d is None for d in dollars) else sum(dollars),  # type: ignore[arg-type]
            "wall_s": sum(c.wall_s * c.runs for c in self.configs) / max(1, self.workers),
        }

    def to_json(self) -> dict:
        return {
            "model": self.model, "sim": self.sim, "latency_s": self.latency_s, "workers": self.workers,
            "configurations": [c.__dict__ | {"total_dollars": c.total_dollars()} for c in self.configs],
            "total": self.totals(),
        }


def sample_spec(spec: SweepSpec, sim: str, seeds: int) -> SweepSpec:
    """The spec cut to `seeds` seeds per grid, every LLM run on the simulated model, no cache and no quotas."""
    grids = []
    for g in spec.grids:
        uses_llm = any(p.uses_llm for p in g.planners)
        grids.append(replace(g, seeds=g.seeds[:seeds], models=[sim] if uses_llm else [],
                             settings=g.settings.replace({"llm.cache_mode": "off"})))
    return replace(spec, name=f"{spec.name}-estimate", grids=grids, cache_path=None, rate_limits={}, pictures=False)


def _spec_counts(spec: SweepSpec, model: str) -> dict[tuple[str, str], int]:
    """Runs per (planner label, domain) the real sweep makes for `model`: its LLM runs on that model (one model's worth
    of seeds when the spec does not name it) and the baselines, once."""
    runs = spec.runs()
    named = any(r.model == model for r in runs)
    seeds: dict[tuple[str, str], set[int]] = defaultdict(set)
    for r in runs:
        if r.model in ("none", model) or not named:
            seeds[(r.label, r.domain.name)].add(r.seed)  # the label, as the records name the planner
    return {k: len(v) for k, v in seeds.items()}


def summarise(records: list[RunRecord], counts: dict[tuple[str, str], int], model: str, latency_s: float) -> list[ConfigEstimate]:
    price = price_for(model)
    by_config: dict[tuple[str, str], list[RunRecord]] = defaultdict(list)
    for r in records:
        by_config[(r.planner, r.domain)].append(r)
    out = []
    for key in sorted(counts):
        rs = by_config.get(key, [])
        n = len(rs)
        if not n:
            continue
        mean = lambda f, rs=rs, n=n: sum(f(r) for r in rs) / n  # noqa: E731
        tokens = {k: mean(lambda r, k=k: sum(r.counters.get(f"tokens_{role}_{k}", 0)
                                              for role in TOKEN_ROLES))
                  for k in ("input", "thinking", "output")}
        calls = mean(lambda r: r.llm_calls)
        usage = Usage(round(tokens["input"]), round(tokens["thinking"]), round(tokens["output"]))
        out.append(ConfigEstimate(
            planner=key[0], domain=key[1], runs=counts[key], sampled=n, solved=sum(r.outcome == "solved" for r in rs),
            calls=calls, input=tokens["input"], thinking=tokens["thinking"], output=tokens["output"],
            wall_s=mean(lambda r: r.run_time_s) + calls * latency_s,
            dollars=None if price is None else price.cost(usage),
        ))
    return out


def estimate(spec: SweepSpec, model: str, *, sim: str = DEFAULT_SIM, seeds: int = 2, latency_s: float = 0.0,
             workers: int | None = None, progress: bool = False) -> Estimate:
    """Run the sample and return the estimate (the sample's store lives in a temporary directory)."""
    from llmtamp.experiments.sweep import run_sweep

    if not is_sim(sim):
        raise ConfigError(f"--sim must be a sim: model name, not {sim!r}")
    ErrorModel.parse(sim)
    if seeds < 1:
        raise ConfigError(f"--seeds must be positive, not {seeds}")
    if not (latency_s >= 0 and math.isfinite(latency_s)):  # nan fails every comparison
        raise ConfigError(f"--latency must be a finite number of seconds, not negative, not {latency_s}")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be positive, not {workers}")
    counts = _spec_counts(spec, model)
    sample = sample_spec(spec, sim, seeds)
    with tempfile.TemporaryDirectory(prefix="llmtamp-estimate-") as tmp:
        db = Path(tmp) / "sample.sqlite"
        records = run_sweep(sample, db, workers=workers or spec.workers, progress=progress).records
    return Estimate(model, sim, latency_s, spec.workers, summarise(records, counts, model, latency_s))
