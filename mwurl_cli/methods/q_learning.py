"""Tabular Q-learning (paper §2.3; Watkins 1989) with epsilon-greedy exploration and random tie-breaking."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from mwurl_cli.kernels import argmax_random_tie, max_row, randint, seed_state, take_step, uniform
from mwurl_cli.mdp import TabularMDP, greedy_policy
from mwurl_cli.methods.base import MethodSpec, Setting, episode_buffers
from mwurl_cli.params import Check, param, prob


@dataclass(frozen=True)
class QLearningParams:
    """Hyperparameters of tabular Q-learning."""

    alpha: float = param(
        0.1,
        "learning rate of Q(s,a) <- (1-alpha) Q(s,a) + alpha (r + gamma max_a' Q(s',a'))",
        Check("float", 0.0, 1.0, lo_open=True),
    )
    epsilon: float = prob(0.1, "exploration: a uniformly random action with this probability, else a greedy one")
    epsilon_final: float | None = prob(
        None, "if set, epsilon decays linearly to this value over epsilon_decay episodes", nullable=True
    )
    epsilon_decay: int | None = param(
        None, "episodes over which epsilon decays (null: the whole run)", Check("int", 1, 100_000_000, nullable=True)
    )
    q_init: float = param(
        0.0, "initial Q for every (s, a); above the best return it explores optimistically", Check("float", -1e9, 1e9)
    )


class QLearning:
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
        p, m = self.params, self.mdp
        eps_final = p.epsilon if p.epsilon_final is None else p.epsilon_final
        decay = p.epsilon_decay or self.setting.episodes
        out = episode_buffers(count)
        run_q_learning(
            m.next_state,
            m.prob,
            self.train_reward,
            m.reward,
            m.terminal,
            m.goal,
            m.start,
            self.q,
            self.rng,
            p.alpha,
            self.setting.gamma,
            p.epsilon,
            eps_final,
            decay,
            self.setting.max_steps,
            first,
            count,
            out["return"],
            out["discounted_return"],
            out["steps"],
            out["goal"],
            out["train_return"],
            self.trace,
        )
        return out

    def policy(self) -> np.ndarray:
        """The greedy policy of Q, ties split evenly (the exact mean of the kernel's random tie-breaking)."""
        return greedy_policy(self.q)


@njit(cache=True)
def epsilon_at(episode, eps0, eps1, decay):  # pragma: no cover - compiled
    """Linear decay from eps0 to eps1 over `decay` episodes, then eps1."""
    frac = min(1.0, episode / decay)
    return eps0 + (eps1 - eps0) * frac


@njit(cache=True)
def run_q_learning(
    next_state,
    prob,
    reward,
    task_reward,
    terminal,
    goal,
    start,
    q,
    rng,
    alpha,
    gamma,
    eps0,
    eps1,
    decay,
    max_steps,
    first,
    count,
    out_return,
    out_disc,
    out_steps,
    out_goal,
    out_train,
    trace,
):  # pragma: no cover - compiled
    """Run `count` episodes of epsilon-greedy Q-learning on `reward`, updating q (S, A) and rng (4,) in place.

    Returns are logged in the maze's own `task_reward`, and in the training reward in out_train.
    """
    n_actions = q.shape[1]
    for e in range(count):
        eps = epsilon_at(first + e, eps0, eps1, decay)
        s = start
        ret, disc, scale, train = 0.0, 0.0, 1.0, 0.0
        t = 0
        while t < max_steps:
            if uniform(rng) < eps:
                a = randint(rng, n_actions)
            else:
                a = argmax_random_tie(q, s, rng)
            j, s2, r = take_step(next_state, prob, reward, s, a, rng, trace, t)
            # §2.3: Q(s,a) <- (1-alpha) Q(s,a) + alpha (r + gamma max_a Q(s',a)); no bootstrap from a terminal s'.
            target = r
            if not terminal[s2]:
                target += gamma * max_row(q, s2)
            q[s, a] += alpha * (target - q[s, a])
            train += r
            task = task_reward[s, a, j]
            ret += task
            disc += scale * task
            scale *= gamma
            s = s2
            t += 1
            if terminal[s]:
                break
        out_return[e] = ret
        out_disc[e] = disc
        out_steps[e] = t
        out_goal[e] = goal[s]
        out_train[e] = train


SPEC = MethodSpec(
    name="q-learning",
    params=QLearningParams,
    build=QLearning,
    summary="tabular Q-learning, epsilon-greedy with random tie-breaking (paper §2.3)",
)
