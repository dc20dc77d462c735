"""The compiled loops of Sarsa's and Expected Sarsa's episodes (methods/sarsa.py). This module imports numba (see
`model.jit`): it is imported where its kernels are about to run."""

from __future__ import annotations

from mwurl_cli.methods.kernels.q_learning import epsilon_at
from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import NEW_EPISODE, end_episode, epsilon_greedy, first_state, max_row, record, step, tally


@njit(cache=True, inline="always")
def expected_q(q, s, eps):  # pragma: no cover - compiled
    """sum_a pi(a|s) Q(s, a) for pi epsilon-greedy on q[s] with ties split evenly (as the draws break them)."""
    n, best = q.shape[1], max_row(q, s)
    ties, total, best_sum = 0, 0.0, 0.0
    for a in range(n):
        total += q[s, a]
        if q[s, a] == best:
            ties += 1
            best_sum += q[s, a]
    return eps * total / n + (1.0 - eps) * best_sum / ties


@njit(cache=True)
def run_sarsa(model, reward, q, rng, h, first, log, expected):  # pragma: no cover - compiled
    """Episodes first, first + 1, ... (one per entry of log) of Sarsa, or Expected Sarsa when `expected`, on
    `reward`; updates q (S, A) and rng (4,) in place. No bootstrap from a terminal s'."""
    for e in range(log.ret.shape[0]):
        eps = epsilon_at(first + e, h)
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        a = epsilon_greedy(q, s, eps, rng)
        while t < h.max_steps:
            j, s2 = step(model, s, a, rng)
            record(log, t, s, a, j)
            target, a2 = reward[s, a, j], 0
            if not model.terminal[s2]:
                if expected:
                    target += h.gamma * expected_q(q, s2, eps)
                else:
                    a2 = epsilon_greedy(q, s2, eps, rng)  # chosen before the update, as in the book's pseudo-code
                    target += h.gamma * q[s2, a2]
            q[s, a] += h.alpha * (target - q[s, a])
            acc = tally(acc, model.reward[s, a, j], reward[s, a, j], h.gamma)
            t += 1
            s = s2
            if model.terminal[s]:
                break
            a = epsilon_greedy(q, s, eps, rng) if expected else a2
        end_episode(log, e, acc, t, model, s)
