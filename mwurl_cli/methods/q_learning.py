"""Tabular Q-learning (paper §2.3; Watkins 1989) with epsilon-greedy exploration and random tie-breaking."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mwurl_cli.methods.base import Method, MethodSpec, Setting, episode_log, model_of
from mwurl_cli.model.arrays import seed_state
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP, greedy_policy
from mwurl_cli.params import Check, param, prob


@dataclass(frozen=True)
class QLearningParams:
    """Hyperparameters of tabular Q-learning."""

    alpha: float = param(
        0.1,
        "learning rate of Q(s,a) <- (1-alpha) Q(s,a) + alpha (r + gamma max_a' Q(s',a'))",
        Check(0.0, 1.0, lo_open=True),
    )
    epsilon: float = prob(0.1, "exploration: a uniformly random action with this probability, else a greedy one")
    epsilon_final: float | None = prob(
        None, "if set, epsilon decays linearly to this value over epsilon_decay episodes"
    )
    epsilon_decay: int | None = param(
        None, "episodes over which epsilon decays (null: the whole run)", Check(1, 100_000_000)
    )
    q_init: float = param(
        0.0, "initial Q for every (s, a); above the best return it explores optimistically", Check(-1e9, 1e9)
    )


class QLearning(Method):
    """Q-learning on one maze and seed: Q (S, A) and the kernel's generator state."""

    def __init__(self, mdp: TabularMDP, params: QLearningParams, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.q = np.full((mdp.n_states, mdp.n_actions), float(params.q_init))
        self.rng = seed_state(seq)
        #: The reward it learns from (S, A, 3): the maze's own, unless a reward-experts combination replaces it.
        self.train_reward = mdp.reward.copy()
        #: The last episode as rows (state, action, outcome), its first out["steps"][-1] rows; for the human session.
        self.trace = np.zeros((setting.max_steps, 3), dtype=np.int64)

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        compiled = kernel_module("mwurl_cli.methods.kernels.q_learning")

        out, log = episode_log(count, self.trace)
        compiled.run_q_learning(model_of(self.mdp), self.train_reward, self.q, self.rng, q_hyper(self), first, log)
        return out

    def policy(self) -> np.ndarray:
        """The greedy policy of Q, ties split evenly (the exact mean of the kernel's random tie-breaking)."""
        return greedy_policy(self.q)

    def behaviour(self, episode: int) -> np.ndarray:
        """The epsilon-greedy policy of episode `episode`: a random action with probability epsilon, else greedy."""
        compiled = kernel_module("mwurl_cli.methods.kernels.q_learning")

        return epsilon_greedy_policy(self.q, compiled.epsilon_at(episode, q_hyper(self)))


def epsilon_greedy_policy(q: np.ndarray, epsilon: float) -> np.ndarray:
    """pi(a|s) = epsilon / A + (1 - epsilon) greedy(a|s), the greedy part with ties split evenly."""
    return epsilon / q.shape[1] + (1.0 - epsilon) * greedy_policy(q)


class QHyper(NamedTuple):
    """Q-learning's numbers as its kernel takes them (epsilon from eps0 to eps1 over `decay` episodes)."""

    alpha: float
    gamma: float
    eps0: float
    eps1: float
    decay: int
    max_steps: int


def q_hyper(method: QLearning) -> QHyper:
    """The kernel's numbers of a Q-learning-like method (its params have alpha and the epsilon schedule)."""
    p, setting = method.params, method.setting
    eps1 = p.epsilon if p.epsilon_final is None else p.epsilon_final
    return QHyper(p.alpha, setting.gamma, p.epsilon, eps1, p.epsilon_decay or setting.episodes, setting.max_steps)


SPEC = MethodSpec(
    name="q-learning",
    params=QLearningParams,
    build=QLearning,
    summary="tabular Q-learning, epsilon-greedy with random tie-breaking (paper §2.3)",
    colour="#332288",  # indigo (Paul Tol's muted scheme)
)
