"""The §3 rules: hand-computed rounds, halving, weighted majority, scaling, and the theorem's bound as a property."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mwurl_cli.methods import mwu as rules
from mwurl_cli.methods.kernels import mwu
from mwurl_cli.model.arrays import seed_state


def test_two_experts_linear_by_hand():
    logw = np.zeros(2)
    for m in ([1.0, -0.5], [-1.0, 0.5], [0.0, 1.0]):
        mwu.update(logw, np.array(m), 0.25, rules.LINEAR)
    w = np.array([0.75 * 1.25 * 1.0, 1.125 * 0.875 * 0.75])
    np.testing.assert_allclose(np.exp(logw), w, rtol=1e-15)
    np.testing.assert_allclose(mwu.probabilities(logw), w / w.sum(), rtol=1e-15)


def test_two_experts_exponential_by_hand():
    logw = np.zeros(2)
    for m in ([1.0, -0.5], [-1.0, 0.5], [0.0, 1.0]):
        mwu.update(logw, np.array(m), 0.25, rules.EXP)
    np.testing.assert_allclose(np.exp(logw), np.exp([-0.25 * 0.0, -0.25 * 1.0]), rtol=1e-15)


def test_halving_is_the_linear_rule_at_one_half():
    logw = np.zeros(3)
    mwu.halving(logw, np.array([True, False, True]))
    mwu.halving(logw, np.array([True, False, False]))
    np.testing.assert_allclose(np.exp(logw), [0.25, 1.0, 0.5])


def test_weights_never_underflow():
    logw = np.zeros(2)
    for _ in range(5000):
        mwu.update(logw, np.array([1.0, 0.0]), 0.5, rules.LINEAR)
    # The loser's weight is 0.5^5000: stored as a plain float it would be exactly 0 (and the two weights' ratio
    # lost); as a log-weight it is exact.
    assert np.isfinite(logw).all() and logw[0] == pytest.approx(5000 * np.log(0.5), rel=1e-12) and logw[1] == 0.0
    assert np.exp(logw[0]) == 0.0
    p = mwu.probabilities(logw)
    assert p[1] == 1.0 and p.sum() == 1.0


def test_weighted_majority_and_its_ties():
    rng = seed_state(np.random.SeedSequence(0))
    assert mwu.weighted_majority(np.log([3.0, 1.0, 1.0]), np.array([0, 1, 1]), 2, rng) == 0
    assert mwu.weighted_majority(np.log([1.0, 1.0, 1.0]), np.array([0, 1, 1]), 2, rng) == 1
    picks = [mwu.weighted_majority(np.zeros(2), np.array([0, 1]), 2, rng) for _ in range(4000)]
    assert 0.45 < np.mean(picks) < 0.55


def test_sampling_follows_the_weights():
    rng = seed_state(np.random.SeedSequence(3))
    logw = np.log([1.0, 3.0])
    picks = np.array([mwu.sample(logw, rng) for _ in range(20000)])
    assert abs(picks.mean() - 0.75) < 0.015


def test_max_min_loss():
    assert mwu.max_min_loss(-3.0, -3.0, 1.0) == 1.0
    assert mwu.max_min_loss(1.0, -3.0, 1.0) == -1.0
    assert mwu.max_min_loss(-1.0, -3.0, 1.0) == 0.0
    assert mwu.max_min_loss(2.0, 2.0, 2.0) == 0.0  # degenerate: no information, neutral


losses = st.integers(2, 6).flatmap(
    lambda n: st.lists(st.lists(st.floats(-1, 1, allow_nan=False), min_size=n, max_size=n), min_size=1, max_size=120)
)


@settings(max_examples=200, deadline=None)
@given(losses, st.floats(0.01, 0.5))
def test_linear_rule_obeys_the_theorem_for_any_losses(seq, eta):
    """AHK Theorem 2.1: for every i and T, sum_t p_t.m_t <= sum_t m_t(i) + eta sum_t |m_t(i)| + ln N / eta."""
    m = np.array(seq)
    n = m.shape[1]
    logw = np.zeros(n)
    alg, own, absum = 0.0, np.zeros(n), np.zeros(n)
    for row in m:
        alg += float(mwu.probabilities(logw) @ row)
        own += row
        absum += np.abs(row)
        mwu.update(logw, row, eta, rules.LINEAR)
        assert np.isfinite(logw).all()
        assert (alg <= own + eta * absum + math.log(n) / eta + 1e-9).all()
        assert abs(mwu.probabilities(logw).sum() - 1.0) < 1e-12


@settings(max_examples=200, deadline=None)
@given(losses, st.floats(0.01, 1.0))
def test_exponential_rule_obeys_hedge_bound(seq, eta):
    """AHK Theorem 2.3: sum_t p_t.m_t <= sum_t m_t(i) + eta sum_t p_t.m_t^2 + ln N / eta."""
    m = np.array(seq)
    n = m.shape[1]
    logw = np.zeros(n)
    alg, own, second = 0.0, np.zeros(n), 0.0
    for row in m:
        p = mwu.probabilities(logw)
        alg += float(p @ row)
        second += float(p @ row**2)
        own += row
        mwu.update(logw, row, eta, rules.EXP)
        assert (alg <= own + eta * second + math.log(n) / eta + 1e-9).all()
