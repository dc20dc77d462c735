"""The compiled loops of policy experts' rounds, the factored form's episodes and its q-pi signal
(methods/policy_experts.py). This module imports numba (see `model.jit`): it is imported where its kernels are about
to run."""

from __future__ import annotations

import numpy as np

from mwurl_cli.model.exact import evaluate_whole
from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import (
    NEW_EPISODE,
    end_episode,
    first_state,
    max_row,
    sample_row,
    softmax_row,
    step,
    tally,
)


@njit(cache=True)
def play_round(model, s, actions, G, eta, n, gamma, rng, visits, acc):  # pragma: no cover - compiled
    """Follow one deterministic policy for up to n steps from s; actions[s] == -1 is drawn from softmax(eta G[s]).

    Counts visits (S,) of the states acted in, adds to acc = (return, discounted return, scale) of the episode;
    returns (state, steps, episode ended).
    """
    w = np.zeros(G.shape)
    t, tallied = 0, (acc[0], acc[1], acc[2], 0.0)
    while t < n:
        if actions[s] < 0:
            actions[s] = sample_row(w, s, softmax_row(G, s, eta, w), rng)
        a = actions[s]
        j, s2 = step(model, s, a, rng)
        r = model.reward[s, a, j]
        tallied = tally(tallied, r, r, gamma)
        visits[s] += 1
        s = s2
        t += 1
        if model.terminal[s]:
            break
    acc[0], acc[1], acc[2] = tallied[0], tallied[1], tallied[2]
    return s, t, bool(model.terminal[s])


@njit(cache=True)
def run_factored(model, G, x, h, first, rng, stats, episodes, log):  # pragma: no cover - compiled
    """Episodes of factored policy experts with fixed scores x (S, A), one per entry of `episodes` (the episode
    log); one row per round into log; returns the rows.

    stats = (rounds, sum_t p_t.l_t, sum_t p_t.l_t^2, sum_s max_a G(s, a)) is carried across calls. The law of each
    round is the product of the per-state softmaxes of eta G, drawn state by state at first visit.
    """
    n_states, n_actions = G.shape
    actions = np.full(n_states, -1, dtype=np.int64)
    visits = np.zeros(n_states, dtype=np.int64)
    order = np.zeros(h.n, dtype=np.int64)  # the states acted in this round, in order of first visit
    q = np.zeros((h.n, n_actions))  # and their q_s before the round
    w = np.zeros(G.shape)
    rows = 0
    for e in range(episodes.ret.shape[0]):
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        while True:
            if h.q_pi:
                q_pi_scores(model, G, h, w, x)
            k, steps, done = 0, 0, False
            while steps < min(h.n, h.max_steps - t):
                if actions[s] < 0:
                    total = softmax_row(G, s, h.eta, w)  # q_s = softmax(eta G(s, .))
                    actions[s] = sample_row(w, s, total, rng)
                    for b in range(n_actions):
                        q[k, b] = w[s, b] / total
                    order[k] = s
                    k += 1
                a = actions[s]
                j, s2 = step(model, s, a, rng)
                acc = tally(acc, model.reward[s, a, j], model.reward[s, a, j], h.gamma)
                visits[s] += 1
                s = s2
                steps += 1
                if model.terminal[s]:
                    done = True
                    break
            t += steps
            score_round(G, x, h, stats, (order, q, k), actions, visits, steps, log, rows)
            log[rows, 1] = first + e
            rows += 1
            if done or t >= h.max_steps:
                break
        end_episode(episodes, e, acc, t, model, s)
    return rows


@njit(cache=True)
def q_pi_scores(model, G, h, w, x):  # pragma: no cover - compiled
    """x (S, A): the exact Q over max_steps - 1 steps of the marginal policy softmax(eta G), scaled to [0, 1]; `w` is
    scratch (S, A)."""
    n_states, n_actions = G.shape
    k_count = model.prob.shape[2]
    weight = np.zeros((n_states, n_actions * k_count))
    r_pi = np.zeros(n_states)
    for s in range(n_states):
        total = softmax_row(G, s, h.eta, w)
        for a in range(n_actions):
            pi = w[s, a] / total
            for j in range(k_count):
                weight[s, a * k_count + j] = pi * model.prob[s, a, j]
                r_pi[s] += pi * model.prob[s, a, j] * model.reward[s, a, j]
    targets = model.next_state.reshape(n_states, n_actions * k_count)
    v, _ = evaluate_whole(targets, weight, r_pi, model.terminal, model.goal, h.gamma, h.max_steps - 1, False)
    for s in range(n_states):
        lo, hi = np.inf, -np.inf
        for a in range(n_actions):
            acc = 0.0
            for j in range(k_count):
                acc += model.prob[s, a, j] * (model.reward[s, a, j] + h.gamma * v[model.next_state[s, a, j]])
            x[s, a] = acc
            lo, hi = min(lo, acc), max(hi, acc)
        for a in range(n_actions):
            if not h.max_min:
                x[s, a] = min(1.0, max(0.0, (x[s, a] + h.bound) / (2.0 * h.bound)))
            else:  # a state where every action scores the same is uninformative: the neutral 1/2
                x[s, a] = (x[s, a] - lo) / (hi - lo) if hi > lo else 0.5


@njit(cache=True, inline="always")
def score_round(G, x, h, stats, picked, actions, visits, steps, log, row):  # pragma: no cover - compiled
    """A round's losses and update: l_t(i) = 1 - 2 sum_s (N_t(s)/n_t) x_t(s, pi_i(s)), G(s, .) += 2 (N_t(s)/n_t)
    x_t(s, .) for the k states of picked = (order, q, k), acted in (first visit first) with q_s before the round;
    the round's row of experts.csv (but its episode) into log[row]."""
    order, q, k = picked
    sampled, mean, var = 0.0, 0.0, 0.0
    for i in range(k):
        v = order[i]
        wv = visits[v] / steps
        sampled += wv * x[v, actions[v]]
        m1, m2 = 0.0, 0.0
        for b in range(G.shape[1]):
            m1 += q[i, b] * x[v, b]
            m2 += q[i, b] * x[v, b] * x[v, b]
        mean += wv * m1
        var += wv * wv * (m2 - m1 * m1)
        old = max_row(G, v)
        for b in range(G.shape[1]):
            G[v, b] += 2.0 * wv * x[v, b]
        stats[3] += max_row(G, v) - old
        actions[v] = -1
        visits[v] = 0
    expected = 1.0 - 2.0 * mean
    stats[0] += 1.0
    stats[1] += expected
    stats[2] += expected * expected + 4.0 * var  # E_p[l^2]: the states' choices are independent
    log[row, 0], log[row, 2], log[row, 3], log[row, 4] = stats[0], steps, 1.0 - 2.0 * sampled, expected
    log[row, 5] = stats[1] - (stats[0] - stats[3])  # regret against min_i L(i) = T - sum_s max_a G
    log[row, 6] = h.eta * stats[2] + h.log_n / h.eta  # AHK Theorem 2.3
