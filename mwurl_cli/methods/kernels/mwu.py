"""The compiled loops of the MWU rules of §3 on log-weights, callable from numpy code and from the method kernels
(methods/mwu.py). This module imports numba (see `model.jit`): it is imported where its kernels are about to run."""

from __future__ import annotations

import math

import numpy as np

from mwurl_cli.methods.mwu import LINEAR
from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import argmax_random_tie, sample_row, softmax_row


@njit(cache=True, inline="always")
def log_factor(loss, eta, rule):  # pragma: no cover - compiled
    """log of the factor an expert's weight is multiplied by for `loss` in [-1, 1]: log(1 - eta loss) or -eta loss."""
    if rule == LINEAR:
        return math.log1p(-eta * loss)
    return -eta * loss


@njit(cache=True)
def update(logw, loss, eta, rule):  # pragma: no cover - compiled
    """One round for every expert: logw (N,) += log_factor(loss (N,), eta, rule), in place."""
    for i in range(logw.shape[0]):
        logw[i] += log_factor(loss[i], eta, rule)


@njit(cache=True)
def halving(logw, wrong):  # pragma: no cover - compiled
    """§3.1's halving algorithm: the linear rule with eta = 1/2 and loss 1 for a wrong expert, 0 for a right one."""
    for i in range(logw.shape[0]):
        logw[i] += log_factor(1.0 if wrong[i] else 0.0, 0.5, LINEAR)


@njit(cache=True)
def probabilities(logw):  # pragma: no cover - compiled
    """p(i) = w(i) / sum_j w(j), computed as a softmax of logw - max(logw) so it never underflows to 0/0."""
    p = np.exp(logw - np.max(logw))
    return p / p.sum()


@njit(cache=True)
def sample(logw, rng):  # pragma: no cover - compiled
    """An expert drawn with probability w(i) / sum_j w(j) (the paper's 'uniformly, i.e. with probability p_t(i)')."""
    table = logw.reshape(1, logw.shape[0])
    w = np.zeros(table.shape)
    return sample_row(w, 0, softmax_row(table, 0, 1.0, w), rng)


@njit(cache=True)
def weighted_majority(logw, advice, n_options, rng):  # pragma: no cover - compiled
    """Algorithm 1's choice: the option whose advisers (advice (N,) of option indices) carry the most weight.

    Ties between options are broken uniformly at random.
    """
    m = np.max(logw)
    votes = np.zeros((1, n_options))
    for i in range(logw.shape[0]):
        votes[0, advice[i]] += math.exp(logw[i] - m)
    return argmax_random_tie(votes, 0, rng)


@njit(cache=True, inline="always")
def max_min_loss(x, lo, hi):  # pragma: no cover - compiled
    """§4's scaling of a score x in [lo, hi] to a loss in [-1, 1]: 1 - 2 (x - lo) / (hi - lo); 0 when hi == lo."""
    if hi <= lo:
        return 0.0
    return 1.0 - 2.0 * (x - lo) / (hi - lo)
