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
from mwurl_cli.methods.q_learning import QLearning, QLearningParams, q_hyper
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.params import Check, param


@dataclass(frozen=True)
class SarsaParams(QLearningParams):
    """Hyperparameters of Sarsa: Q-learning's, with its own target."""

    alpha: float = param(
        0.1,
        "step size of Q(s,a) <- Q(s,a) + alpha (r + gamma Q(s',a') - Q(s,a)), a' the next action taken",
        Check(0.0, 1.0, lo_open=True),
    )


@dataclass(frozen=True)
class ExpectedSarsaParams(QLearningParams):
    """Hyperparameters of Expected Sarsa: Q-learning's, with its own target."""

    alpha: float = param(
        0.1,
        "step size of Q(s,a) <- Q(s,a) + alpha (r + gamma sum_a' pi(a'|s') Q(s',a') - Q(s,a)), pi epsilon-greedy",
        Check(0.0, 1.0, lo_open=True),
    )


class Sarsa(QLearning):
    """Q-learning's state (Q, the generator, the trace), deployed and behaving as it does; only the target differs.
    `expected` selects Expected Sarsa's."""

    expected = False

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        compiled = kernel_module("mwurl_cli.methods.kernels.sarsa")

        out, log = episode_log(count, self.trace)
        h = q_hyper(self)
        compiled.run_sarsa(model_of(self.mdp), self.train_reward, self.q, self.rng, h, first, log, self.expected)
        return out


class ExpectedSarsa(Sarsa):
    expected = True


SARSA = MethodSpec(
    name="sarsa",
    params=SarsaParams,
    build=Sarsa,
    summary="Sarsa: on-policy TD control, epsilon-greedy (Sutton & Barto §6.4)",
    colour="#CC6677",  # rose (Paul Tol's muted scheme)
)
EXPECTED_SARSA = MethodSpec(
    name="expected-sarsa",
    params=ExpectedSarsaParams,
    build=ExpectedSarsa,
    summary="Expected Sarsa: the expectation of Q(s', .) under the epsilon-greedy policy (Sutton & Barto §6.6)",
    colour="#44AA99",  # teal (Paul Tol's muted scheme)
)
