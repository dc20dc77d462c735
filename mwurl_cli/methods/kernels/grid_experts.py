"""The compiled loops of grid experts' episodes and updates (methods/grid_experts.py). This module imports numba (see
`model.jit`): it is imported where its kernels are about to run."""

from __future__ import annotations

import numpy as np

from mwurl_cli.methods.kernels.mwu import log_factor, max_min_loss
from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import (
    NEW_EPISODE,
    end_episode,
    first_state,
    max_row,
    record,
    sample_row,
    softmax_row,
    step,
    tally,
)


@njit(cache=True, inline="always")
def apply_update(logw, r_min, r_max, s, a, g, eta, rule):  # pragma: no cover - compiled
    """§4.2's update of state s's experts for window sum g: R_min, R_max first, then l, believer a and the others."""
    r_min[s] = min(r_min[s], g)
    r_max[s] = max(r_max[s], g)
    loss = max_min_loss(g, r_min[s], r_max[s])  # 0 while max == min (the first visit); R_max > R_min: a signal
    # Believer: w (1 - eta l); non-believers: w (1 + eta l), i.e. the loss -l.
    believer, others = log_factor(loss, eta, rule), log_factor(-loss, eta, rule)
    for b in range(logw.shape[1]):
        logw[s, b] += believer if b == a else others


@njit(cache=True)
def run_grid_experts(model, logw, r_min, r_max, rng, h, log, out_entropy, out_share):  # pragma: no cover - compiled
    """One episode per entry of log; a window never crosses an episode end (pending updates are flushed with
    truncated sums). Per episode: the mean entropy of the visited states' experts and the share of states that
    have had a signal (R_max > R_min)."""
    n = h.n
    win_s, win_a, win_r = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), np.zeros(n)
    visited = np.zeros(logw.shape[0], dtype=np.bool_)
    # exp(logw[s] - max) and its sum, kept until state s's experts are next updated.
    cache_w, cache_total = np.zeros(logw.shape), np.zeros(logw.shape[0])
    cache_ok = np.zeros(logw.shape[0], dtype=np.bool_)
    for e in range(log.ret.shape[0]):
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        visited[:] = False
        while t < h.max_steps:
            if not cache_ok[s]:
                cache_total[s] = softmax_row(logw, s, 1.0, cache_w)
                cache_ok[s] = True
            a = sample_row(cache_w, s, cache_total[s], rng)
            j, s2 = step(model, s, a, rng)
            record(log, t, s, a, j)
            r = model.reward[s, a, j]
            win_s[t % n], win_a[t % n], win_r[t % n] = s, a, r
            visited[s] = True
            acc = tally(acc, r, r, h.gamma)
            t += 1
            if t >= n:  # the window that started at t - n is complete: G = r_{t-n} + ... + r_{t-1}
                k0, g = t % n, 0.0
                for i in range(n):
                    g += win_r[i]
                apply_update(logw, r_min, r_max, win_s[k0], win_a[k0], g, h.eta, h.rule)
                cache_ok[win_s[k0]] = False
            s = s2
            if model.terminal[s]:
                break
        # Flush the windows still open, oldest first, each with the rewards it saw before the episode ended.
        for i in range(max(0, t - n + 1), t):
            g = 0.0
            for u in range(i, t):
                g += win_r[u % n]
            apply_update(logw, r_min, r_max, win_s[i % n], win_a[i % n], g, h.eta, h.rule)
            cache_ok[win_s[i % n]] = False
        end_episode(log, e, acc, t, model, s)
        out_entropy[e] = _mean_entropy(logw, visited, cache_w, cache_total, cache_ok)
        out_share[e] = _signal_share(r_min, r_max, model.terminal)


@njit(cache=True, inline="always")
def _mean_entropy(logw, visited, cache_w, cache_total, cache_ok):  # pragma: no cover - compiled
    """Mean over the visited states of the entropy of their experts' distribution (the cache filled as it goes)."""
    h, cnt = 0.0, 0
    for v in range(logw.shape[0]):
        if visited[v]:
            if not cache_ok[v]:
                cache_total[v] = softmax_row(logw, v, 1.0, cache_w)
                cache_ok[v] = True
            # H = -sum_b p_b log p_b with p_b = w_b / T and log w_b = logw[v, b] - max: one log per state.
            m = max_row(logw, v)
            acc = 0.0
            for b in range(logw.shape[1]):
                acc += cache_w[v, b] * (logw[v, b] - m)
            h += np.log(cache_total[v]) - acc / cache_total[v]
            cnt += 1
    return h / max(cnt, 1)


@njit(cache=True, inline="always")
def _signal_share(r_min, r_max, terminal):  # pragma: no cover - compiled
    """The share of non-terminal states whose experts have had a signal (R_max > R_min; never a terminal state)."""
    signaled, live = 0, 0
    for v in range(r_min.shape[0]):
        signaled += r_max[v] > r_min[v]
        live += not terminal[v]
    return signaled / max(live, 1)
