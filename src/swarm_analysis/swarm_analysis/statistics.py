"""Comparison statistics shared by the campaigns and the sweep: summary values, the two-sided
Wilcoxon rank-sum test and the win/tie/loss reading of it; for the closed-loop sweep the intervals
and corrections a reviewer asks for (issue #26): Wilson score intervals of rates (a zero-count cell
states its upper bound: 0/1000 -> <= 0.38 %), percentile-bootstrap intervals of medians (seeded),
the Vargha-Delaney A12 effect size beside every p, the Wilcoxon signed-rank test for runs paired by
seed, and Holm's step-down correction across a table's comparisons.

The rank-sum test is Mann–Whitney U, asymptotic with tie and continuity correction (as MATLAB's
``ranksum`` for samples this size); p = 1 when both samples are one repeated value. A win (loss)
is p < ``SIGNIFICANCE`` with the reference's median below (above) the other's — ties broken by
the mean rank (U statistic); anything else is a tie.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import binomtest, mannwhitneyu, wilcoxon

SIGNIFICANCE = 0.05
CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 2000


def ranksum_p(reference: NDArray[np.float64], other: NDArray[np.float64]) -> tuple[float, float]:
    """Two-sided Wilcoxon rank-sum p-value and U statistic of ``reference`` vs ``other``."""
    if np.unique(np.concatenate([reference, other])).size == 1:
        return 1.0, reference.size * other.size / 2.0
    test = mannwhitneyu(reference, other, alternative="two-sided", method="asymptotic", use_continuity=True)
    return float(test.pvalue), float(test.statistic)


def outcome(reference: NDArray[np.float64], other: NDArray[np.float64], p: float, u: float) -> str:
    """'win', 'loss' or 'tie' of the reference against another algorithm at p < SIGNIFICANCE."""
    if p >= SIGNIFICANCE:
        return "tie"
    difference = float(np.median(reference) - np.median(other))
    if difference == 0:
        difference = u - reference.size * other.size / 2.0
    return "win" if difference < 0 else "loss" if difference > 0 else "tie"


def statistics(values: NDArray[np.float64]) -> dict[str, float]:
    """mean, std (ddof 1), best, worst, median of final values."""
    return {
        "mean": float(values.mean()),
        "std": float(values.std(ddof=1)) if values.size > 1 else 0.0,
        "best": float(values.min()),
        "worst": float(values.max()),
        "median": float(np.median(values)),
    }


def wilson_interval(count: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of the rate count / trials (scipy's binomtest); (0, 1) without trials."""
    if trials == 0:
        return 0.0, 1.0
    interval = binomtest(int(count), int(trials)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(interval.low), float(interval.high)


def median_interval(values: ArrayLike, seed: int = 0, resamples: int = BOOTSTRAP_RESAMPLES,
                    confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Percentile-bootstrap interval of the median of values (n,), ``resamples`` resamples from ``seed``."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return math.nan, math.nan
    rows = np.random.default_rng(seed).integers(0, values.size, (resamples, values.size))
    medians = np.median(values[rows], axis=1)
    tail = 50.0 * (1.0 - confidence)
    low, high = np.percentile(medians, [tail, 100.0 - tail])
    return float(low), float(high)


def a12(reference: ArrayLike, other: ArrayLike) -> float:
    """Vargha-Delaney A12: P(reference > other) + P(reference = other) / 2 over all pairs (0.5: no effect)."""
    reference, other = np.asarray(reference, dtype=float), np.asarray(other, dtype=float)
    greater = (reference[:, None] > other[None, :]).sum()
    equal = (reference[:, None] == other[None, :]).sum()
    return float((greater + 0.5 * equal) / (reference.size * other.size))


def holm(pvalues: ArrayLike) -> NDArray[np.float64]:
    """Holm's step-down adjusted p-values (same order as given; NaN entries are left out and stay NaN)."""
    p = np.asarray(pvalues, dtype=float)
    adjusted = np.full(p.shape, np.nan)
    valid = np.flatnonzero(~np.isnan(p))
    order = valid[np.argsort(p[valid], kind="stable")]
    scaled = (len(order) - np.arange(len(order))) * p[order]
    adjusted[order] = np.minimum(np.maximum.accumulate(scaled), 1.0)
    return adjusted


def signed_rank_p(x: ArrayLike, y: ArrayLike) -> float:
    """Two-sided Wilcoxon signed-rank p of the pairs (x_i, y_i) (scipy; zero differences dropped); 1 when every
    pair is equal."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if not np.any(x != y):
        return 1.0
    return float(wilcoxon(x, y, alternative="two-sided").pvalue)
