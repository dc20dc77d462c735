"""Across-seed statistics: exact tiny cases and properties."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mwurl_cli.analysis.stats import bootstrap_band, bootstrap_ci, iqm, mann_whitney, probability_of_improvement, smooth


def test_iqm_drops_a_quarter_at_each_end():
    assert iqm(np.array([1, 2, 3, 4, 100, 5, 6, 7])) == 4.5
    assert iqm(np.array([3.0])) == 3.0 and iqm(np.array([1.0, 9.0, 2.0])) == 4.0


def test_bootstrap_contains_the_estimate_and_shrinks_with_more_seeds():
    rng = np.random.Generator(np.random.PCG64(0))
    few = np.array([0.0, 1.0, 0.0, 1.0])
    many = np.tile(few, 10)
    lo4, hi4 = bootstrap_ci(few, rng=rng)
    lo40, hi40 = bootstrap_ci(many, rng=rng)
    assert lo4 <= 0.5 <= hi4 and lo40 <= 0.5 <= hi40
    assert hi40 - lo40 < 0.5 * (hi4 - lo4)
    assert all(math.isnan(v) for v in bootstrap_ci(np.array([2.0]), rng=rng))


def test_bootstrap_band_and_smoothing():
    rng = np.random.Generator(np.random.PCG64(0))
    curves = np.array([[0.0, 1.0, 2.0], [2.0, 3.0, 4.0]])
    lo, hi = bootstrap_band(curves, rng)
    assert (lo <= curves.mean(axis=0)).all() and (curves.mean(axis=0) <= hi).all()
    np.testing.assert_allclose(smooth(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1.0, 2.0, 4.0, 6.0])


def test_probability_of_improvement_counts_ties_half():
    assert probability_of_improvement(np.array([1.0, 2.0]), np.array([0.0, 3.0])) == 0.5
    assert probability_of_improvement(np.array([1.0]), np.array([1.0])) == 0.5


def test_mann_whitney_exact_small_samples():
    u, p = mann_whitney(np.array([1.0, 2, 3]), np.array([4.0, 5, 6]))
    assert u == 0 and math.isclose(p, 0.1)  # 2 * 1 / C(6, 3)
    _, p = mann_whitney(np.arange(5.0), np.arange(5.0) + 10)
    assert math.isclose(p, 2 / 252)
    _, p = mann_whitney(np.array([1.0, 1, 1]), np.array([1.0, 1, 1]))
    assert p == 1.0


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-100, 100), min_size=2, max_size=12), st.lists(st.floats(-100, 100), min_size=1, max_size=12))
def test_properties(x, y):
    x, y = np.array(x), np.array(y)
    lo, hi = bootstrap_ci(x, rng=np.random.Generator(np.random.PCG64(1)))
    assert lo <= x.mean() + 1e-9 and x.mean() <= hi + 1e-9
    assert math.isclose(probability_of_improvement(x, y) + probability_of_improvement(y, x), 1.0)
    _, p = mann_whitney(x, y)
    assert 0.0 <= p <= 1.0


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=60),
    st.integers(1, 70),
    st.lists(st.integers(0, 59), max_size=10),
)
def test_smoothing_at_some_points_is_the_whole_curve_there_bit_for_bit(y, window, picked):
    y = np.array(y)
    at = np.unique([i for i in picked if i < len(y)]).astype(np.int64)
    assert smooth(y, window, at).tobytes() == smooth(y, window)[at].tobytes()
    naive = [np.mean(y[max(0, i - window + 1) : i + 1]) for i in range(len(y))]
    np.testing.assert_allclose(smooth(y, window), naive, rtol=1e-9, atol=1e-3)


values = st.lists(st.sampled_from([-2.5, -1.0, 0.0, 0.1, 1.0, 3.0]) | st.floats(-1e6, 1e6), min_size=1, max_size=80)


@settings(max_examples=300, deadline=None)
@given(values, values)
def test_probability_of_improvement_is_the_mean_over_every_pair_to_the_last_bit(x, y):
    pairs = (np.array(x)[:, None] > np.array(y)[None, :]) + 0.5 * (np.array(x)[:, None] == np.array(y)[None, :])
    assert probability_of_improvement(np.array(x), np.array(y)) == float(pairs.mean())


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-100, 100), min_size=2, max_size=300), st.integers(1, 5000))
def test_the_bootstrap_drawn_in_pieces_is_the_bootstrap_drawn_at_once(x, values):
    """bootstrap_ci holds BOOT_VALUES resampled values at a time; the interval is that of all 2,000 resamples
    drawn in one call, bit for bit, whatever the size of the pieces."""
    import mwurl_cli.analysis.stats as stats

    x = np.array(x)
    rng = np.random.Generator(np.random.PCG64(3))
    samples = x[rng.integers(0, len(x), size=(stats.N_BOOT, len(x)))]
    levels = [(1 - stats.LEVEL) / 2, (1 + stats.LEVEL) / 2]
    whole = tuple(float(v) for v in np.quantile(samples.mean(axis=1), levels))
    saved = stats.BOOT_VALUES
    try:
        stats.BOOT_VALUES = values
        assert bootstrap_ci(x, rng=np.random.Generator(np.random.PCG64(3))) == whole
    finally:
        stats.BOOT_VALUES = saved


@settings(max_examples=30, deadline=None)
@given(values.filter(lambda v: len(v) >= 2), values.filter(lambda v: len(v) >= 2), st.booleans())
def test_the_improvement_interval_counted_together_is_the_one_drawn_resample_by_resample(x, y, same_size):
    """The reliability figure's interval of P(best > other): its resamples are drawn in one call where the seed
    counts are equal and counted all at once, and equal the definition, one resample at a time, to the last bit."""
    from mwurl_cli.analysis.figure_data import ESTIMATE_BOOT, LEVEL, _improvement

    best, other = np.array(x), np.array(y if not same_size else (y * len(x))[: len(x)])
    rng = np.random.Generator(np.random.PCG64(3))
    draws = [
        probability_of_improvement(
            best[rng.integers(0, len(best), len(best))], other[rng.integers(0, len(other), len(other))]
        )
        for _ in range(ESTIMATE_BOOT)
    ]
    lo, hi = np.quantile(draws, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    got = _improvement(best, other, np.random.Generator(np.random.PCG64(3)))
    assert (got.lo, got.hi) == (float(lo), float(hi))
