"""Compute-cost metrics of a run: a FLOP estimate and a dollar cost (DESIGN.md run record).

FLOPs follow the paper for LLM planners: 2 FLOPs per token per active parameter, with 1e10 active
parameters assumed for every hosted model. For engineered planners (no LLM) we charge the run's CPU
seconds at CPU_FLOPS_PER_SECOND, the peak double-precision rate of one modern x86 core: about
3 GHz x 16 FLOP/cycle (two 256-bit FMA units) = 4.8e10, rounded to 5e10. It is a ceiling: the
planners run scalar Python and C++ search far below peak, so the estimate never flatters them.
"""

from __future__ import annotations

from llmtamp.records import COUNTER_FIELDS, TOKEN_KINDS, RunRecord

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


def cost_usd(record: RunRecord) -> float | None:
    """Dollar cost of the run's tokens: 0 without an LLM; the run's own figure when it computed one (its
    ledger prices each model it used); else the record's tokens at the model's list price (the LLM
    package's price table); None when that price is unknown, never 0.
    """
    if record.llm == "none":
        return 0.0
    if record.cost_usd is not None:
        return record.cost_usd
    from llmtamp.llm.accounting import price_for
    from llmtamp.llm.types import Usage

    price = price_for(record.model)
    if price is None:
        return None
    tokens = {kind: 0 for kind in TOKEN_KINDS}
    for f in TOKEN_FIELDS:
        tokens[f.rsplit("_", 1)[1]] += int(record.counters.get(f, 0))
    return price.cost(Usage(**tokens))
