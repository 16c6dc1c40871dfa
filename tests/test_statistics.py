"""hexgait.study.measures.statistics against hand-computed references (the t quantile for n = 10 is
2.262, not the 1.96 of a normal interval; Spearman's rho as Pearson's r of average ranks)."""

import math

import numpy as np
import pytest
from scipy import stats

from hexgait.study.measures.statistics import (
    bootstrap_ci,
    distinct_outcomes,
    mean_ci,
    paired_mean,
    paired_success,
    spearman,
)


def _ranks(v):
    v = np.asarray(v, dtype=float)
    order = np.argsort(v, kind="stable")
    r = np.empty(len(v))
    r[order] = np.arange(len(v), dtype=float)
    for value in np.unique(v):
        r[v == value] = r[v == value].mean()
    return r


def test_mean_ci_is_student_t():
    x = np.array([0.12, 0.40, 0.33, 0.51, 0.18, 0.29, 0.44, 0.25, 0.37, 0.30])
    c = mean_ci(x)
    half = 2.2621571628 * x.std(ddof=1) / math.sqrt(10)  # t(0.975, 9)
    assert c.n == 10 and c.mean == pytest.approx(x.mean())
    assert c.ci_low == pytest.approx(x.mean() - half, rel=1e-9)
    assert c.ci_high == pytest.approx(x.mean() + half, rel=1e-9)
    normal_half = 1.96 * x.std(ddof=1) / math.sqrt(10)
    assert (c.ci_high - c.ci_low) / (2 * normal_half) == pytest.approx(1.154, abs=0.001)


def test_mean_ci_edge_cases():
    assert mean_ci([]).n == 0 and math.isnan(mean_ci([]).mean)
    one = mean_ci([0.3])
    assert one.n == 1 and one.mean == 0.3 and math.isnan(one.ci_low)
    same = mean_ci([0.2, 0.2, 0.2])
    assert same.sd == 0.0 and same.ci_low == same.ci_high == 0.2
    assert mean_ci([1.0, np.nan, 3.0]).n == 2


def test_spearman_matches_ranks_and_gives_p():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 5, 40).astype(float)  # ties
    y = x + rng.normal(0, 1.5, 40)
    c = spearman(x, y)
    assert c.rho == pytest.approx(np.corrcoef(_ranks(x), _ranks(y))[0, 1], rel=1e-12)
    assert 0 < c.p < 0.01 and c.n == 40
    flat = spearman([1, 1, 1], [1, 2, 3])
    assert math.isnan(flat.rho) and math.isnan(flat.p)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]).rho == pytest.approx(-1.0)


def test_bootstrap_covers_the_median_and_is_seeded():
    x = np.random.default_rng(2).exponential(1.0, 60)
    low, high = bootstrap_ci(x)
    assert low < np.median(x) < high
    assert (low, high) == bootstrap_ci(x)
    assert all(math.isnan(v) for v in bootstrap_ci([1.0, 1.0, 1.0]))


def test_distinct_outcomes_counts_rounded_values():
    assert distinct_outcomes([0.10001, 0.10002, 0.2, np.nan]) == 2
    assert distinct_outcomes([0.1, 0.2, 0.3], decimals=0) == 1
    # rows: final positions to 1 mm; a row counts once, a row with a nan not at all
    finals = [(0.1001, 2.0), (0.1004, 2.0), (0.1001, 2.1), (np.nan, 1.0)]
    assert distinct_outcomes(finals, decimals=3) == 2


# ---------------------------------------------------------------------------------------------
# Paired comparisons (the benchmark's common random numbers), against naive versions


def _binom_cdf(k: int, n: int, p: float) -> float:
    return sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(k + 1))


def _naive_mcnemar(a_only: int, b_only: int) -> float:
    """Two-sided exact McNemar p: double the smaller tail of Binomial(d, 1/2), at most 1."""
    d = a_only + b_only
    k = min(a_only, b_only)
    return min(1.0, 2 * _binom_cdf(k, d, 0.5))


def _naive_clopper_pearson(k: int, n: int, alpha: float = 0.05) -> tuple[float, float]:
    """By bisection on the binomial tails (no beta quantiles)."""
    def solve(f, target):
        lo, hi = 0.0, 1.0
        for _ in range(80):
            mid = (lo + hi) / 2
            if f(mid) > target:
                lo = mid
            else:
                hi = mid
        return (lo + hi) / 2

    low = 0.0 if k == 0 else solve(lambda p: 1 - (1 - _binom_cdf(k - 1, n, p)), 1 - alpha / 2)
    high = 1.0 if k == n else solve(lambda p: _binom_cdf(k, n, p), alpha / 2)
    return low, high


@pytest.mark.parametrize(("a_only", "b_only", "both", "neither"),
                         [(5, 0, 10, 5), (6, 0, 10, 4), (1, 7, 2, 10), (3, 3, 4, 0), (0, 0, 9, 1)])
def test_paired_success_is_mcnemars_exact_test(a_only, b_only, both, neither):
    a = [1] * a_only + [0] * b_only + [1] * both + [0] * neither
    b = [0] * a_only + [1] * b_only + [1] * both + [0] * neither
    n = len(a)
    result = paired_success(a, b)
    assert result.n == n
    assert result.diff == pytest.approx((a_only - b_only) / n)
    d = a_only + b_only
    if d == 0:
        assert (result.ci_low, result.ci_high, result.p) == (0.0, 0.0, 1.0)
        assert not result.separated
        return
    assert result.p == pytest.approx(_naive_mcnemar(a_only, b_only), rel=1e-9)
    low, high = _naive_clopper_pearson(a_only, d)
    assert result.ci_low == pytest.approx(d / n * (2 * low - 1), abs=1e-6)
    assert result.ci_high == pytest.approx(d / n * (2 * high - 1), abs=1e-6)
    assert result.ci_low <= result.diff <= result.ci_high
    # the interval and the test agree
    assert result.separated == (result.p < 0.05)


def test_paired_mean_is_the_paired_t_interval():
    rng = np.random.default_rng(3)
    a = rng.normal(1.0, 0.1, 12)
    b = a - 0.05 + rng.normal(0, 0.02, 12)  # b a little worse, seed by seed
    b[4] = np.nan  # an undefined value drops its pair
    result = paired_mean(a, b)
    keep = np.isfinite(b)
    d = a[keep] - b[keep]
    n = d.size
    half = stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / math.sqrt(n)
    assert result.n == n == 11
    assert result.diff == pytest.approx(d.mean())
    assert (result.ci_low, result.ci_high) == pytest.approx((d.mean() - half, d.mean() + half))
    assert result.separated and result.p < 1e-6
    # unpaired, the same shift hides in the spread between seeds
    assert mean_ci(a[keep]).ci_low < mean_ci(b[keep]).ci_high


def test_paired_mean_edge_cases():
    same = paired_mean([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert (same.diff, same.ci_low, same.ci_high, same.p) == (0.0, 0.0, 0.0, 1.0)
    shifted = paired_mean([1.5, 2.5], [1.0, 2.0])
    assert (shifted.diff, shifted.ci_low, shifted.p) == (0.5, 0.5, 0.0) and shifted.separated
    assert math.isnan(paired_mean([1.0], [0.0]).ci_low)
    assert paired_mean([], []).n == 0
    with pytest.raises(ValueError, match="pairs"):
        paired_mean([1.0, 2.0], [1.0])
