"""The statistics of the experiments, from scipy.stats rather than by hand: a condition's
mean with its Student-t confidence interval, Spearman's rank correlation with its p-value, a
bootstrap interval where no normal approximation should be trusted, and the number of
distinct outcomes among a condition's seeds (how independent its trials really were)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

#: Confidence level of every interval the experiments report.
CONFIDENCE = 0.95


@dataclass(frozen=True)
class MeanCI:
    """n, mean, sample sd and the Student-t interval of the mean (nan below n = 2)."""

    n: int
    mean: float
    sd: float
    ci_low: float
    ci_high: float

    def as_dict(self, prefix: str = "") -> dict[str, float | int]:
        return {f"{prefix}{k}": v for k, v in asdict(self).items()}


def mean_ci(values: Sequence[float] | np.ndarray, confidence: float = CONFIDENCE) -> MeanCI:
    """The mean of the finite values with its t interval: mean ± t(n-1) · sd / sqrt(n)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return MeanCI(0, math.nan, math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if n == 1:
        return MeanCI(1, mean, math.nan, math.nan, math.nan)
    if np.all(x == x[0]):
        return MeanCI(n, float(x[0]), 0.0, float(x[0]), float(x[0]))
    sd = float(x.std(ddof=1))
    low, high = stats.t.interval(confidence, n - 1, loc=mean, scale=sd / math.sqrt(n))
    return MeanCI(n, mean, sd, float(low), float(high))


def bootstrap_ci(values: Sequence[float] | np.ndarray, statistic=np.median, *,
                 confidence: float = CONFIDENCE, resamples: int = 2000, seed: int = 0
                 ) -> tuple[float, float]:
    """A BCa bootstrap interval of `statistic` (scipy.stats.bootstrap), seeded; nan when
    fewer than 3 finite values or all equal."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 3 or np.all(x == x[0]):
        return (math.nan, math.nan)
    result = stats.bootstrap((x,), statistic, confidence_level=confidence,
                             n_resamples=resamples, method="BCa",
                             rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


@dataclass(frozen=True)
class ProportionCI:
    """k successes of n trials: the rate and its Wilson score interval (nan for n = 0)."""

    n: int
    k: int
    rate: float
    ci_low: float
    ci_high: float


def proportion_ci(k: int, n: int, confidence: float = CONFIDENCE) -> ProportionCI:
    """The success rate k / n with its Wilson score interval (scipy.stats.binomtest): unlike
    the normal approximation it stays inside [0, 1] and is not empty at 0 % or 100 %."""
    if n == 0:
        return ProportionCI(0, 0, math.nan, math.nan, math.nan)
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence,
                                                       method="wilson")
    return ProportionCI(int(n), int(k), k / n, float(ci.low), float(ci.high))


@dataclass(frozen=True)
class Correlation:
    rho: float
    p: float
    n: int

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def spearman(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> Correlation:
    """Spearman's rho and its two-sided p-value (scipy.stats.spearmanr) over the pairs where
    both are finite; nan when a side is constant or fewer than 2 pairs remain (with 2 pairs
    rho is +-1 and p is nan)."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    n = int(a.size)
    if n < 2 or np.all(a == a[0]) or np.all(b == b[0]):
        return Correlation(math.nan, math.nan, n)
    result = stats.spearmanr(a, b)
    rho = float(np.clip(result.statistic, -1.0, 1.0))
    return Correlation(rho, float(result.pvalue) if n > 2 else math.nan, n)


def distinct_outcomes(values: Sequence[float] | np.ndarray, decimals: int = 4) -> int:
    """How many different outcomes (values, or rows of an (n, d) array such as final x, y
    positions; rounded to `decimals`, 0.1 mm for metres) a condition's seeds gave: 10 seeds
    with 2 distinct outcomes are 2 trials, not 10. Rows with a non-finite value are left out."""
    x = np.asarray(values, dtype=float)
    x = x.reshape(len(x), -1)
    x = x[np.isfinite(x).all(axis=1)]
    return int(np.unique(np.round(x, decimals), axis=0).shape[0])


@dataclass(frozen=True)
class PairedDifference:
    """The mean of a - b over n pairs (the same seed under two controllers), its interval and
    a two-sided p-value; nan below n = 2."""

    n: int
    diff: float
    ci_low: float
    ci_high: float
    p: float

    @property
    def separated(self) -> bool:
        """Whether the interval excludes 0: the pairs differ beyond their noise."""
        return bool(self.ci_low > 0 or self.ci_high < 0)


_NO_PAIRS = PairedDifference(0, math.nan, math.nan, math.nan, math.nan)


def paired_success(a: Sequence[bool] | np.ndarray, b: Sequence[bool] | np.ndarray, *,
                   confidence: float = CONFIDENCE) -> PairedDifference:
    """The success-rate difference of paired episodes (a - b) by McNemar's exact test: given
    the d discordant pairs of n, the pairs where only `a` succeeded follow Binomial(d, pi),
    pi = 1/2 without a difference (p: scipy.stats.binomtest(a_only, d, 0.5)), and the
    difference is (d / n)(2 pi - 1), so the Clopper-Pearson interval of pi gives its exact
    conditional interval; the two agree (the interval excludes 0 exactly when p < 1 -
    confidence). No discordant pair: the difference is 0 on these seeds, [0, 0], p = 1."""
    x = np.asarray(a, dtype=bool)
    y = np.asarray(b, dtype=bool)
    if x.shape != y.shape:
        raise ValueError(f"paired_success: {x.shape} against {y.shape} pairs")
    n = int(x.size)
    if n == 0:
        return _NO_PAIRS
    only_a, only_b = int(np.sum(x & ~y)), int(np.sum(~x & y))
    discordant = only_a + only_b
    diff = (only_a - only_b) / n
    if discordant == 0:
        return PairedDifference(n, diff, 0.0, 0.0, 1.0)
    test = stats.binomtest(only_a, discordant, 0.5)
    ci = test.proportion_ci(confidence_level=confidence, method="exact")
    scale = discordant / n
    return PairedDifference(n, diff, scale * (2 * float(ci.low) - 1),
                            scale * (2 * float(ci.high) - 1), float(test.pvalue))


def paired_mean(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, *,
                confidence: float = CONFIDENCE) -> PairedDifference:
    """The mean difference of paired values (pairs where both are finite) with the paired
    Student-t interval and p (scipy.stats.ttest_rel). All differences equal: that
    difference, a zero-width interval and p = 1 if it is 0, else 0."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired_mean: {x.shape} against {y.shape} pairs")
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    n = int(x.size)
    if n < 2:
        return _NO_PAIRS if n == 0 else PairedDifference(1, float(x[0] - y[0]), math.nan,
                                                          math.nan, math.nan)
    d = x - y
    diff = float(d.mean())
    if np.all(d == d[0]):
        return PairedDifference(n, diff, diff, diff, 1.0 if diff == 0 else 0.0)
    result = stats.ttest_rel(x, y)
    ci = result.confidence_interval(confidence_level=confidence)
    return PairedDifference(n, diff, float(ci.low), float(ci.high), float(result.pvalue))
