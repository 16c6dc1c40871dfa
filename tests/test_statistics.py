"""hexgait.study.measures.statistics against hand-computed references (the t quantile for n = 10 is
2.262, not the 1.96 of a normal interval; Spearman's rho as Pearson's r of average ranks)."""

import math

import numpy as np
import pytest

from hexgait.study.measures.statistics import bootstrap_ci, distinct_outcomes, mean_ci, spearman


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
