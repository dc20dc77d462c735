"""The compiled loops of Q-learning's episodes (methods/q_learning.py). This module imports numba (see `model.jit`): it
is imported where its kernels are about to run."""

from __future__ import annotations

from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import (
    NEW_EPISODE,
    end_episode,
    epsilon_greedy,
    first_state,
    max_row,
    record,
    step,
    tally,
)


@njit(cache=True, inline="always")
def epsilon_at(episode, h):  # pragma: no cover - compiled
    """Linear decay from h.eps0 to h.eps1 over h.decay episodes, then h.eps1."""
    frac = min(1.0, episode / h.decay)
    return h.eps0 + (h.eps1 - h.eps0) * frac


@njit(cache=True)
def run_q_learning(model, reward, q, rng, h, first, log):  # pragma: no cover - compiled
    """Episodes first, first + 1, ... of epsilon-greedy Q-learning on `reward` (one per entry of log), updating
    q (S, A) and rng (4,) in place; returns are logged in the maze's own reward and in `reward`."""
    for e in range(log.ret.shape[0]):
        eps = epsilon_at(first + e, h)
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        while t < h.max_steps:
            a = epsilon_greedy(q, s, eps, rng)
            j, s2 = step(model, s, a, rng)
            record(log, t, s, a, j)
            # §2.3: Q(s,a) <- (1-alpha) Q(s,a) + alpha (r + gamma max_a Q(s',a)); no bootstrap from a terminal s'.
            target = reward[s, a, j]
            if not model.terminal[s2]:
                target += h.gamma * max_row(q, s2)
            q[s, a] += h.alpha * (target - q[s, a])
            acc = tally(acc, model.reward[s, a, j], reward[s, a, j], h.gamma)
            s = s2
            t += 1
            if model.terminal[s]:
                break
        end_episode(log, e, acc, t, model, s)
