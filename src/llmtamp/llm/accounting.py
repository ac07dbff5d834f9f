"""Token, time and dollar accounting of one run's LLM use.

`TokenLedger` sums usage per planner role (pddl, sampling, integrated, model) and kind (input,
thinking, output), plus calls, LLM time and quota wait; `counters()` gives the RunRecord
`tokens_{role}_{kind}` fields. Prices are list prices in USD per million tokens; thinking tokens
are billed as output (as both providers do). A model without a known price costs None, never 0.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from llmtamp.llm.types import ROLES, Usage
from llmtamp.records import TOKEN_KINDS, RunRecord

log = logging.getLogger(__name__)

LEDGER_LOG = "llm_calls.jsonl"  # in a run's artifacts directory: one line per LLM call, written as it happens

# The paper's FLOPs approximation for LLM calls: 2 * tokens * active parameters, at 1e10 parameters
LLM_FLOPS_PER_TOKEN = 2 * 1e10


@dataclass(frozen=True)
class Price:
    input_per_m: float
    output_per_m: float  # also charged for thinking tokens

    def cost(self, usage: Usage) -> float:
        return (usage.input * self.input_per_m + (usage.thinking + usage.output) * self.output_per_m) / 1e6


# provider:model -> price; a model name matches its own entry or the longest listed prefix
PRICES: dict[str, Price] = {
    "gemini:gemini-2.5-flash": Price(0.30, 2.50),
    "gemini:gemini-2.5-flash-lite": Price(0.10, 0.40),
    "gemini:gemini-2.5-pro": Price(1.25, 10.00),
    "gemini:gemini-3-flash": Price(0.50, 3.00),
    "openai:gpt-5-mini": Price(0.25, 2.00),
    "openai:gpt-5-nano": Price(0.05, 0.40),
    "openai:gpt-5": Price(1.25, 10.00),
    "local:": Price(0.0, 0.0),  # runs in process: no bill
    "openai:sim:": Price(0.0, 0.0),  # the simulator (llmtamp.sim) behind the openai: backend
}


def price_for(spec: str, prices: dict[str, Price] | None = None) -> Price | None:
    """The price of `provider:model`, by exact name or longest matching prefix; None if unknown."""
    table = PRICES if prices is None else prices
    if spec in table:
        return table[spec]
    matches = [k for k in table if spec.startswith(k)]
    return table[max(matches, key=len)] if matches else None


class TokenLedger:
    """Thread-safe running totals; one per run, shared by all chats of the run's models."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._usage: dict[str, Usage] = {r: Usage() for r in ROLES}
        self._by_model: dict[str, Usage] = {}
        self.llm_calls = 0
        self.llm_time_s = 0.0  # original latency (replayed calls count what they took when recorded)
        self.llm_wall_s = 0.0  # time actually spent in LLM calls in this process
        self.quota_wait_s = 0.0
        self.cached_calls = 0
        self.log_path: Path | None = None  # a JSONL file that gets one line per call (the run's LEDGER_LOG)

    def __repr__(self) -> str:
        """Calls, seconds and tokens per role that used any, e.g. `TokenLedger(3 calls, 1.20 s LLM time,
        pddl: 900 in / 0 thinking / 120 out)`: what a user prints after a solve."""
        with self._lock:
            roles = [f"{role}: {u.input} in / {u.thinking} thinking / {u.output} out"
                     for role, u in self._usage.items() if u.total]
            head = f"{self.llm_calls} call{'' if self.llm_calls == 1 else 's'}, {self.llm_time_s:.2f} s LLM time"
            if self.cached_calls:
                head += f", {self.cached_calls} cached"
            if self.quota_wait_s:
                head += f", {self.quota_wait_s:.2f} s quota wait"
        return f"TokenLedger({', '.join([head, *roles])})"

    def add(self, spec: str, role: str, usage: Usage, latency_s: float, wall_s: float, cached: bool) -> None:
        with self._lock:
            if self.log_path is not None:  # one line per call, appended as it happens: a killed run keeps them
                line = {"unix_time": time.time(), "model": spec, "role": role, **usage.to_dict(),
                        "latency_s": latency_s, "cached": cached}
                try:
                    with open(self.log_path, "a", encoding="utf-8") as fh:
                        fh.write(json.dumps(line) + "\n")
                except OSError as exc:
                    log.warning("could not append to the token ledger %s: %s", self.log_path, exc)
            self._usage[role] = self._usage.get(role, Usage()) + usage
            self._by_model[spec] = self._by_model.get(spec, Usage()) + usage
            self.llm_calls += 1
            self.llm_time_s += latency_s
            self.llm_wall_s += wall_s
            self.cached_calls += int(cached)

    def add_quota_wait(self, seconds: float) -> None:
        with self._lock:
            self.quota_wait_s += seconds

    def usage(self, role: str | None = None) -> Usage:
        """Usage of one role, or of all roles together."""
        with self._lock:
            if role is not None:
                return self._usage.get(role, Usage())
            total = Usage()
            for u in self._usage.values():
                total = total + u
            return total

    def counters(self) -> dict[str, int]:
        """RunRecord counter fields tokens_{role}_{kind} for every role and kind."""
        with self._lock:
            return {
                f"tokens_{role}_{kind}": getattr(self._usage.get(role, Usage()), kind)
                for role in ROLES
                for kind in TOKEN_KINDS
            }

    def cost_usd(self, prices: dict[str, Price] | None = None) -> float | None:
        """Dollar cost over all models used; None if any model with tokens has no known price."""
        with self._lock:
            items = list(self._by_model.items())
        total = 0.0
        for spec, usage in items:
            if usage.total == 0:
                continue
            price = price_for(spec, prices)
            if price is None:
                return None
            total += price.cost(usage)
        return total

    def flops_estimate(self) -> float:
        """LLM FLOPs as the paper approximates them: 2 * tokens * 1e10 (input, thinking and output)."""
        return LLM_FLOPS_PER_TOKEN * self.usage().total

    @classmethod
    def from_log(cls, path: str | Path) -> "TokenLedger":
        """The totals of a ledger log (see `log_path`): what a run killed before it could report had used."""
        ledger = cls()
        try:
            lines = Path(path).read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError):
            return ledger
        for line in lines:
            try:
                d = json.loads(line)
                ledger.add(d["model"], d["role"], Usage.from_dict(d), float(d["latency_s"]), 0.0, bool(d["cached"]))
            except (ValueError, KeyError, TypeError):
                continue  # a line cut short by the kill
        return ledger

    def fill(self, record: RunRecord) -> None:
        """Set the record's LLM fields to this ledger's totals: tokens per role, llm_calls, llm_time_s,
        quota_wait_s, cost_usd (a run's one ledger; `apply_to` adds several instead)."""
        record.counters.update(self.counters())
        with self._lock:
            record.llm_calls = self.llm_calls
            record.llm_time_s = self.llm_time_s
            record.quota_wait_s = self.quota_wait_s
        record.cost_usd = self.cost_usd()

    def apply_to(self, record: RunRecord) -> None:
        """Add this ledger's totals to a run record: token counters, llm_calls, llm_time_s,
        quota_wait_s and the LLM share of flops_estimate; set cost_usd (None when a price is unknown)."""
        for name, value in self.counters().items():
            record.counters[name] = record.counters.get(name, 0) + value
        with self._lock:
            record.llm_calls += self.llm_calls
            record.llm_time_s += self.llm_time_s
            record.quota_wait_s += self.quota_wait_s
        record.flops_estimate += self.flops_estimate()
        record.cost_usd = self.cost_usd()

    def summary(self) -> dict[str, object]:
        return {
            **self.counters(),
            "llm_calls": self.llm_calls,
            "llm_time_s": self.llm_time_s,
            "llm_wall_s": self.llm_wall_s,
            "quota_wait_s": self.quota_wait_s,
            "cached_calls": self.cached_calls,
            "cost_usd": self.cost_usd(),
        }
