"""The paper's tests: Wilson intervals, exact McNemar, Holm step-down, paired Wilcoxon signed-rank.

McNemar and Holm are written out (a few lines each) so that their edge cases are ours to define:
no discordant pair gives p = 1, and Holm keeps the input order. Wilcoxon uses scipy's exact/normal
distribution but handles the all-ties case (no non-zero difference: p = 1) itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Sequence


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (0, 1) when there is no trial."""
    if n <= 0:
        return (0.0, 1.0)
    if not 0 <= successes <= n:
        raise ValueError(f"successes {successes} outside 0..{n}")
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # the interval holds p; in floating point its ends can miss it by an ulp (0 of 10 gave a lower end of 3e-17,
    # 13 of 13 an upper end below 1), which made the comparison plot's error bars negative
    lo = 0.0 if successes == 0 else min(p, max(0.0, centre - half))
    hi = 1.0 if successes == n else max(p, min(1.0, centre + half))
    return (lo, hi)


@dataclass(frozen=True)
class McNemarResult:
    a_only: int  # pairs where only the first succeeded (n10)
    b_only: int  # pairs where only the second succeeded (n01)
    statistic: int  # min(n10, n01): the binomial tail the p-value is taken at
    p_value: float


def mcnemar_exact(a: Sequence[bool], b: Sequence[bool]) -> McNemarResult:
    """Exact two-sided McNemar test: binomial(n10 + n01, 1/2) on the discordant pairs; p = 1 with none."""
    if len(a) != len(b):
        raise ValueError("McNemar needs paired observations of equal length")
    n10 = sum(1 for x, y in zip(a, b) if x and not y)
    n01 = sum(1 for x, y in zip(a, b) if y and not x)
    n = n10 + n01
    k = min(n10, n01)
    if n == 0:
        return McNemarResult(n10, n01, k, 1.0)
    tail = sum(math.comb(n, i) for i in range(k + 1))
    return McNemarResult(n10, n01, k, min(1.0, 2 * tail / 2**n))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm step-down adjusted p-values, in the input order (monotone, capped at 1)."""
    m = len(p_values)
    order = sorted(range(m), key=lambda i: p_values[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


@dataclass(frozen=True)
class WilcoxonResult:
    n_pairs: int
    a_lower: int  # pairs where the first value is smaller (the first planner was faster)
    b_lower: int
    statistic: float  # min(W+, W-) over non-zero differences
    p_value: float


def wilcoxon_paired(a: Sequence[float], b: Sequence[float]) -> WilcoxonResult:
    """Two-sided Wilcoxon signed-rank test on paired values (zero differences dropped); p = 1 if none remain."""
    if len(a) != len(b):
        raise ValueError("Wilcoxon needs paired observations of equal length")
    diffs = [x - y for x, y in zip(a, b)]
    a_lower = sum(1 for d in diffs if d < 0)
    b_lower = sum(1 for d in diffs if d > 0)
    if a_lower + b_lower == 0:
        return WilcoxonResult(len(diffs), 0, 0, 0.0, 1.0)
    from scipy.stats import wilcoxon

    res = wilcoxon([d for d in diffs if d != 0], zero_method="wilcox", alternative="two-sided", method="auto")
    return WilcoxonResult(len(diffs), a_lower, b_lower, float(res.statistic), min(1.0, float(res.pvalue)))
