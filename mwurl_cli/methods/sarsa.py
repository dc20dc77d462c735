"""Sarsa and Expected Sarsa (Sutton & Barto §6.4, §6.6): on-policy TD control with epsilon-greedy exploration.

Sarsa bootstraps from the action it will take next, Q(s', a') with a' epsilon-greedy; Expected Sarsa from its
expectation under the epsilon-greedy policy, sum_a pi(a|s') Q(s', a). On the cliff walk both learn the value of
the exploring policy, so the path they prefer keeps away from the edge (Figure 6.4), where Q-learning learns the
edge's optimal path and falls in while exploring.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mwurl_cli.methods.base import MethodSpec, episode_log, model_of
from mwurl_cli.methods.q_learning import QLearning, QLearningParams, epsilon_at, q_hyper
from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import NEW_EPISODE, end_episode, epsilon_greedy, first_state, max_row, record, step, tally
from mwurl_cli.params import Check, param


@dataclass(frozen=True)
class SarsaParams(QLearningParams):
    """Hyperparameters of Sarsa and Expected Sarsa: Q-learning's, with their own target."""

    alpha: float = param(
        0.1,
        "step size of Q(s,a) <- Q(s,a) + alpha (r + gamma Q(s',a') - Q(s,a)) (Expected Sarsa: the expectation of "
        "Q(s',.) under the epsilon-greedy policy in place of Q(s',a'))",
        Check("float", 0.0, 1.0, lo_open=True),
    )


class Sarsa(QLearning):
    """Q-learning's state (Q, the generator, the trace), deployed and behaving as it does; only the target differs.
    `expected` selects Expected Sarsa's."""

    expected = False

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        out, log = episode_log(count, self.trace)
        h = q_hyper(self)
        run_sarsa(model_of(self.mdp), self.train_reward, self.q, self.rng, h, first, log, self.expected)
        return out


class ExpectedSarsa(Sarsa):
    expected = True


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


SARSA = MethodSpec(
    name="sarsa",
    params=SarsaParams,
    build=Sarsa,
    summary="Sarsa: on-policy TD control, epsilon-greedy (Sutton & Barto §6.4)",
)
EXPECTED_SARSA = MethodSpec(
    name="expected-sarsa",
    params=SarsaParams,
    build=ExpectedSarsa,
    summary="Expected Sarsa: the expectation of Q(s', .) under the epsilon-greedy policy (Sutton & Barto §6.6)",
)
