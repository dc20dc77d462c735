"""Across-seed statistics: mean, IQM, percentile bootstrap intervals, probability of improvement, Mann-Whitney U.

Arrays of per-seed scores have shape (n_seeds,); curves have shape (n_seeds, n_points). Every function that
resamples takes its `np.random.Generator`; nothing here touches global random state.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

LEVEL = 0.95
N_BOOT = 2000
#: The most resampled values held at once (8 MB, and as much for their indices): 100,000 seeds are resampled 10 at
#: a time, not 2,000. The draws are the same whatever it is (tests/test_stats.py).
BOOT_VALUES = 1_000_000


def iqm(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Interquartile mean: the mean of the middle half, dropping floor(n/4) values at each end (as rliable)."""
    x = np.sort(np.asarray(x, dtype=float), axis=axis)
    n = x.shape[axis]
    cut = n // 4
    return np.take(x, np.arange(cut, n - cut), axis=axis).mean(axis=axis)


def bootstrap_ci(
    x: np.ndarray, statistic=np.mean, rng: np.random.Generator | None = None, n_boot: int = N_BOOT, level: float = LEVEL
) -> tuple[float, float]:
    """Percentile bootstrap interval of `statistic` over seeds x (n,); (nan, nan) for one seed (no interval).
    `statistic(samples, axis=1)` is computed for all resamples at once (np.mean, np.median and `iqm` take axis)."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return math.nan, math.nan
    rng = rng if rng is not None else np.random.Generator(np.random.PCG64(0))
    step = max(1, BOOT_VALUES // len(x))  # resamples drawn at a time (the same draws as all at once)
    stats = [
        statistic(x[rng.integers(0, len(x), size=(min(step, n_boot - i), len(x)))], axis=1)
        for i in range(0, n_boot, step)
    ]
    lo, hi = np.quantile(np.concatenate(stats), [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def bootstrap_band(
    curves: np.ndarray, rng: np.random.Generator, n_boot: int = 1000, level: float = LEVEL
) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise percentile bootstrap interval of the mean of curves (n_seeds, n_points) over seeds."""
    n = curves.shape[0]
    if n < 2:
        return np.full(curves.shape[1], np.nan), np.full(curves.shape[1], np.nan)
    draws = rng.integers(0, n, size=(n_boot, n))
    step = max(1, BOOT_VALUES // (n * max(1, curves.shape[1])))  # resamples at a time
    means = np.concatenate([curves[draws[i : i + step]].mean(axis=1) for i in range(0, n_boot, step)])
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2], axis=0)
    return lo, hi


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 for a random seed of each (the Mann-Whitney U of x divided by n_x n_y), counted
    by sorting y: the pairs below and level with each x, in O((n_x + n_y) log n_y) time and memory. The count is
    exact (halves summed as floats are exact), so it is the mean over all n_x n_y pairs to the last bit."""
    x, y = np.asarray(x, float), np.sort(np.asarray(y, float))
    below, level = np.searchsorted(y, x, "left"), np.searchsorted(y, x, "right")
    u = float(below.sum()) + 0.5 * float((level - below).sum())
    return float(u / (len(x) * len(y))) if len(x) and len(y) else math.nan


def mann_whitney(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Two-sided Mann-Whitney U test of x against y: (U of x, p-value).

    Exact (the permutation distribution of U) when there are no ties and n_x + n_y <= 30; otherwise the normal
    approximation with tie and continuity corrections. p = 1 when either sample is empty or everything ties.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n1, n2 = len(x), len(y)
    if n1 == 0 or n2 == 0:
        return math.nan, 1.0
    u = probability_of_improvement(x, y) * n1 * n2
    both = np.concatenate([x, y])
    ties = len(np.unique(both)) < len(both)
    if not ties and n1 + n2 <= 30:
        counts = _u_counts(n1, n2)
        total = counts.sum()
        k = int(round(min(u, n1 * n2 - u)))
        return float(u), float(min(1.0, 2.0 * counts[: k + 1].sum() / total))
    _, tie_sizes = np.unique(both, return_counts=True)
    n = n1 + n2
    var = n1 * n2 / 12.0 * ((n + 1) - (tie_sizes**3 - tie_sizes).sum() / (n * (n - 1)))
    if var <= 0:
        return float(u), 1.0
    z = (abs(u - n1 * n2 / 2.0) - 0.5) / math.sqrt(var)
    return float(u), float(min(1.0, math.erfc(max(z, 0.0) / math.sqrt(2.0))))


@lru_cache(maxsize=256)
def _u_counts(n1: int, n2: int) -> np.ndarray:
    """Number of arrangements of n1 + n2 distinct values giving each U = 0 .. n1 n2 (the classic recursion)."""
    table = {(0, j): np.ones(1) for j in range(n2 + 1)}
    for i in range(1, n1 + 1):
        table[(i, 0)] = np.ones(1)
        for j in range(1, n2 + 1):
            # The largest value is from x (adds j to U) or from y (adds nothing).
            a, b = table[(i - 1, j)], table[(i, j - 1)]
            out = np.zeros(i * j + 1)
            out[j : j + len(a)] += a
            out[: len(b)] += b
            table[(i, j)] = out
    return table[(n1, n2)]


def final_window(episodes: int) -> int:
    """Episodes averaged for the final return: the last tenth of the run (at least one)."""
    return max(1, episodes // 10)


def smooth(y: np.ndarray, window: int, at: np.ndarray | None = None) -> np.ndarray:
    """Trailing moving average over `window` points along the last axis (shorter at the start); at the indices
    `at` alone where given (the same numbers, without the work for the others)."""
    c = np.cumsum(np.asarray(y, dtype=float), axis=-1)
    at = np.arange(c.shape[-1]) if at is None else np.asarray(at)
    out = c[..., at].copy()
    late = at >= window
    out[..., late] -= c[..., at[late] - window]
    return out / np.minimum(at + 1, window)
