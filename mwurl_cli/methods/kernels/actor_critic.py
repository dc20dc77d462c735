"""The compiled loops of one-step actor-critic's episodes (methods/actor_critic.py). This module imports numba (see
`model.jit`): it is imported where its kernels are about to run."""

from __future__ import annotations

import numpy as np

from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import (
    NEW_EPISODE,
    end_episode,
    first_state,
    record,
    sample_row,
    softmax_row,
    step,
    tally,
)


@njit(cache=True)
def run_actor_critic(model, reward, theta, v, q, rng, h, log):  # pragma: no cover - compiled
    """One episode per entry of log, learning from `reward` and logging returns in the maze's own reward."""
    n_actions = theta.shape[1]
    w = np.zeros(theta.shape)  # w[s] = exp(theta[s] - max): the actor at s, unnormalized, filled when s is entered
    pi = np.zeros(n_actions)
    for e in range(log.ret.shape[0]):
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        total = softmax_row(theta, s, 1.0, w)
        a = sample_row(w, s, total, rng)
        while t < h.max_steps:
            j, s2 = step(model, s, a, rng)
            record(log, t, s, a, j)
            r, done = reward[s, a, j], model.terminal[s2]
            a2, total2 = 0, 0.0
            if not done:
                total2 = softmax_row(theta, s2, 1.0, w)  # if s2 is s, w[s] is now the same and pi below still exact
                a2 = sample_row(w, s2, total2, rng)
            for b in range(n_actions):
                pi[b] = w[s, b] / total
            if h.critic == 0:
                # delta = R + gamma v(S') - v(S); v(S) += alpha_w delta; theta += alpha_theta I delta grad ln pi(A|S).
                delta = r + (0.0 if done else h.gamma * v[s2]) - v[s]
                v[s] += h.alpha_critic * delta
                signal = delta
            else:
                # The paper's Q critic: SARSA's TD error on Q; the actor follows the advantage
                # Q(S,A) - sum_b pi(b|S) Q(S,b).
                delta = r + (0.0 if done else h.gamma * q[s2, a2]) - q[s, a]
                q[s, a] += h.alpha_critic * delta
                baseline = 0.0
                for b in range(n_actions):
                    baseline += pi[b] * q[s, b]
                signal = q[s, a] - baseline
            grow = h.alpha_actor * signal * (acc[2] if h.discount_actor else 1.0)  # acc[2] = gamma^t
            for b in range(n_actions):
                theta[s, b] += grow * ((1.0 if b == a else 0.0) - pi[b])
            acc = tally(acc, model.reward[s, a, j], r, h.gamma)
            t += 1
            if done:
                s = s2
                break
            # The actor at s' was read before theta[s] changed: still exact unless s' is s (a bump).
            total = softmax_row(theta, s, 1.0, w) if s2 == s else total2
            s, a = s2, a2
        end_episode(log, e, acc, t, model, s)
