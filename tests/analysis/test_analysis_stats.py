"""Each test against a small hand-computed example, then against scipy / statsmodels on many random inputs."""

from __future__ import annotations

import math
import random

import pytest

from llmtamp.analysis.stats import holm, mcnemar_exact, wilcoxon_paired, wilson_interval


def test_wilson_hand_computed():
    # 7/10, z = 1.959964: centre (0.7 + z^2/20) / (1 + z^2/10) = 0.64449, half-width 0.24772
    lo, hi = wilson_interval(7, 10)
    assert lo == pytest.approx(0.396778, abs=1e-6)
    assert hi == pytest.approx(0.892209, abs=1e-6)
    # 0/10: lower bound 0, upper z^2/n / (1 + z^2/n) = 0.3841459 / 1.3841459
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.3841459 / 1.3841459), abs=1e-7)
    lo, hi = wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(1 - 0.3841459 / 1.3841459, abs=1e-7)
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def test_wilson_holds_the_rate_exactly():
    for n in range(1, 201):
        for s in range(n + 1):
            lo, hi = wilson_interval(s, n)
            assert lo <= s / n <= hi
            assert (lo == 0.0) == (s == 0) and (hi == 1.0) == (s == n)


def test_wilson_matches_statsmodels():
    proportion_confint = pytest.importorskip("statsmodels.stats.proportion").proportion_confint
    for n in (1, 5, 20, 50):
        for k in range(n + 1):
            assert wilson_interval(k, n) == pytest.approx(proportion_confint(k, n, method="wilson"), abs=1e-12)


def test_mcnemar_hand_computed():
    # n10 = 6, n01 = 1: p = 2 * P(X <= 1 | Bin(7, 1/2)) = 2 * (1 + 7) / 128 = 0.125
    a = [1, 1, 1, 1, 1, 1, 0, 1, 0]
    b = [0, 0, 0, 0, 0, 0, 1, 1, 0]
    res = mcnemar_exact([bool(x) for x in a], [bool(x) for x in b])
    assert (res.a_only, res.b_only, res.statistic) == (6, 1, 1)
    assert res.p_value == 0.125
    # 5 vs 0: p = 2 / 32
    assert mcnemar_exact([True] * 5, [False] * 5).p_value == 0.0625
    # no discordant pair: p = 1 by definition; balanced 3 vs 3: capped at 1
    assert mcnemar_exact([True, False], [True, False]).p_value == 1.0
    assert mcnemar_exact([True] * 3 + [False] * 3, [False] * 3 + [True] * 3).p_value == 1.0


def test_mcnemar_matches_scipy_binomtest():
    from scipy.stats import binomtest

    for n10 in range(0, 26):
        for n01 in range(0, 26):
            a = [True] * n10 + [False] * n01 + [True] * 3
            b = [False] * n10 + [True] * n01 + [True] * 3
            expected = 1.0 if n10 + n01 == 0 else binomtest(n10, n10 + n01, 0.5).pvalue
            assert mcnemar_exact(a, b).p_value == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_holm_hand_computed():
    # sorted 0.005*4 = 0.02, 0.01*3 = 0.03, 0.03*2 = 0.06, max(0.04*1, 0.06) = 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == [1.0, 1.0]
    assert holm([]) == []


def test_holm_matches_statsmodels():
    multipletests = pytest.importorskip("statsmodels.stats.multitest").multipletests
    rng = random.Random(1)
    for _ in range(60):  # multipletests is slow per call (~40 ms)
        m = rng.randrange(1, 30)
        p = [rng.random() ** rng.choice((1, 3, 6)) for _ in range(m)]
        reject, adjusted, _, _ = multipletests(p, alpha=0.05, method="holm")
        ours = holm(p)
        assert ours == pytest.approx(list(adjusted), rel=1e-12)
        assert [q <= 0.05 for q in ours] == list(reject)


def test_wilcoxon_hand_computed():
    # differences 1, -2, 3, 4, 5: ranks 1..5, W- = 2, W+ = 13.
    # Exact: P(W <= 2) = |{}, {1}, {2}| / 2^5 = 3/32, two-sided p = 6/32 = 0.1875
    res = wilcoxon_paired([11, 8, 13, 14, 15], [10, 10, 10, 10, 10])
    assert res.statistic == 2.0
    assert res.p_value == pytest.approx(0.1875)
    assert (res.n_pairs, res.a_lower, res.b_lower) == (5, 1, 4)
    # all ties: no evidence, p = 1
    tie = wilcoxon_paired([3.0, 4.0], [3.0, 4.0])
    assert tie.p_value == 1.0 and tie.n_pairs == 2 and tie.a_lower == tie.b_lower == 0
    # 6 pairs, all the first smaller: p = 2 / 64
    assert wilcoxon_paired([1, 2, 3, 4, 5, 6], [2, 4, 6, 8, 10, 12]).p_value == pytest.approx(2 / 64)


def test_wilcoxon_matches_scipy():
    from scipy.stats import wilcoxon

    rng = random.Random(2)
    for _ in range(100):
        n = rng.randrange(2, 60)
        a = [rng.expovariate(0.1) for _ in range(n)]
        b = [x * rng.uniform(0.5, 1.6) for x in a]
        expected = wilcoxon(a, b)
        res = wilcoxon_paired(a, b)
        assert res.statistic == expected.statistic
        assert res.p_value == pytest.approx(expected.pvalue, rel=1e-12)
        assert math.isfinite(res.p_value)
