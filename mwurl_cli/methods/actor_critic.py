"""§2.4 actor-critic: Sutton & Barto's one-step actor-critic (§13.5), softmax actor, V or the paper's Q critic."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mwurl_cli.methods.base import Method, MethodSpec, Setting, episode_log, model_of
from mwurl_cli.methods.mwu import softmax_rows
from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import (
    NEW_EPISODE,
    end_episode,
    first_state,
    record,
    sample_row,
    seed_state,
    softmax_row,
    step,
    tally,
)
from mwurl_cli.model.mdp import TabularMDP
from mwurl_cli.params import Check, param

CRITICS = {"v": 0, "q": 1}


@dataclass(frozen=True)
class ActorCriticParams:
    """Hyperparameters of tabular one-step actor-critic."""

    alpha_actor: float = param(
        0.1, "step size of the softmax preferences theta(s, a)", Check("float", 0.0, None, lo_open=True)
    )
    alpha_critic: float = param(
        0.2, "step size of the critic V(s) (or Q(s, a))", Check("float", 0.0, 1.0, lo_open=True)
    )
    critic: str = param(
        "v",
        "v: TD error delta = r + gamma V(s') - V(s) drives the actor; q: the paper's Q critic (SARSA) with advantage "
        "Q - sum_a pi Q",
        Check("str", choices=tuple(CRITICS)),
    )
    discount_actor: bool = param(
        True, "scale the actor's step by gamma^t, as in Sutton & Barto's pseudo-code", Check("bool")
    )


class ActorCritic(Method):
    """Preferences theta (S, A), critic values v (S,) and q (S, A), and the generator."""

    def __init__(self, mdp: TabularMDP, params: ActorCriticParams, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.theta = np.zeros((mdp.n_states, mdp.n_actions))
        self.v = np.zeros(mdp.n_states)
        self.q = np.zeros((mdp.n_states, mdp.n_actions))
        self.rng = seed_state(seq)
        self.train_reward = mdp.reward.copy()
        #: The last episode as rows (state, action, outcome), its first out["steps"][-1] rows; for the human session.
        self.trace = np.zeros((setting.max_steps, 3), dtype=np.int64)

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        p, setting = self.params, self.setting
        h = ACHyper(
            p.alpha_actor, p.alpha_critic, CRITICS[p.critic], p.discount_actor, setting.gamma, setting.max_steps
        )
        out, log = episode_log(count, self.trace)
        run_actor_critic(model_of(self.mdp), self.train_reward, self.theta, self.v, self.q, self.rng, h, log)
        return out

    def policy(self) -> np.ndarray:
        """The softmax actor pi(a|s) = exp(theta(s,a)) / sum_b exp(theta(s,b))."""
        return softmax_rows(self.theta)


class ACHyper(NamedTuple):
    """Actor-critic's numbers as its kernel takes them (critic: 0 for V, 1 for Q)."""

    alpha_actor: float
    alpha_critic: float
    critic: int
    discount_actor: bool
    gamma: float
    max_steps: int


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


SPEC = MethodSpec(
    name="actor-critic",
    params=ActorCriticParams,
    build=ActorCritic,
    summary="one-step actor-critic with a softmax actor and a V (or the paper's Q) critic (paper §2.4)",
)
