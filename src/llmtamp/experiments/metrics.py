"""Compute-cost metrics of a run: a FLOP estimate and a dollar cost (DESIGN.md run record).

FLOPs follow the paper for LLM planners: 2 FLOPs per token per active parameter, with 1e10 active
parameters assumed for every hosted model. For engineered planners (no LLM) we charge the run's CPU
seconds at CPU_FLOPS_PER_SECOND, the peak double-precision rate of one modern x86 core: about
3 GHz x 16 FLOP/cycle (two 256-bit FMA units) = 4.8e10, rounded to 5e10. It is a ceiling: the
planners run scalar Python and C++ search far below peak, so the estimate never flatters them.
"""

from __future__ import annotations

import importlib
import logging
from typing import Callable

from llmtamp.records import COUNTER_FIELDS, RunRecord

LOG = logging.getLogger(__name__)

LLM_ACTIVE_PARAMETERS = 1e10
CPU_FLOPS_PER_SECOND = 5e10
TOKEN_FIELDS = tuple(f for f in COUNTER_FIELDS if f.startswith("tokens_"))


def total_tokens(record: RunRecord) -> int:
    return sum(int(record.counters.get(f, 0)) for f in TOKEN_FIELDS)


def flops_estimate(record: RunRecord) -> float:
    """2 * tokens * 1e10 for LLM planners, CPU seconds * CPU_FLOPS_PER_SECOND otherwise."""
    if record.llm != "none":
        return 2.0 * total_tokens(record) * LLM_ACTIVE_PARAMETERS
    return record.cpu_time_s * CPU_FLOPS_PER_SECOND


def cost_usd(record: RunRecord, price_fn: Callable[[str, dict[str, int]], float | None] | None = None) -> float | None:
    """Dollar cost of the run's tokens; 0 without an LLM, None when the model's price is unknown.

    `price_fn(model, tokens)` gets the summed tokens per kind ({"input": n, "thinking": n, "output": n});
    by default it is the LLM package's price table when that is installed.
    """
    if record.llm == "none":
        return 0.0
    price_fn = price_fn or _price_table()
    if price_fn is None:
        return None
    tokens = {kind: 0 for kind in ("input", "thinking", "output")}
    for f in TOKEN_FIELDS:
        tokens[f.rsplit("_", 1)[1]] += int(record.counters.get(f, 0))
    try:
        return price_fn(record.model, tokens)
    except (KeyError, ValueError):
        return None


def _price_table() -> Callable[[str, dict[str, int]], float | None] | None:
    try:
        module = importlib.import_module("llmtamp.llm.prices")
    except ImportError:
        return None
    fn = getattr(module, "cost_usd", None)
    if fn is None:
        LOG.warning("llmtamp.llm.prices has no cost_usd(model, tokens); costs are left unknown")
    return fn
