"""§2.4 actor-critic: Sutton & Barto's one-step actor-critic (§13.5), softmax actor, V or the paper's Q critic."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from mwurl_cli.kernels import sample_row, seed_state, softmax_row, take_step
from mwurl_cli.mdp import TabularMDP
from mwurl_cli.methods.base import MethodSpec, Setting, episode_buffers
from mwurl_cli.mwu import softmax_rows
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


class ActorCritic:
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
        m, p = self.mdp, self.params
        out = episode_buffers(count)
        run_actor_critic(
            m.next_state,
            m.prob,
            self.train_reward,
            m.reward,
            m.terminal,
            m.goal,
            m.start,
            self.theta,
            self.v,
            self.q,
            self.rng,
            p.alpha_actor,
            p.alpha_critic,
            CRITICS[p.critic],
            p.discount_actor,
            self.setting.gamma,
            self.setting.max_steps,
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
        """The softmax actor pi(a|s) = exp(theta(s,a)) / sum_b exp(theta(s,b))."""
        return softmax_rows(self.theta)


@njit(cache=True)
def run_actor_critic(
    next_state,
    prob,
    reward,
    task_reward,
    terminal,
    goal,
    start,
    theta,
    v,
    q,
    rng,
    alpha_actor,
    alpha_critic,
    critic,
    discount_actor,
    gamma,
    max_steps,
    count,
    out_return,
    out_disc,
    out_steps,
    out_goal,
    out_train,
    trace,
):  # pragma: no cover - compiled
    """Run `count` episodes, learning from `reward` and logging returns in `task_reward`."""
    n_actions = theta.shape[1]
    w = np.zeros(theta.shape)  # w[s] = exp(theta[s] - max): the actor at s, unnormalized, filled when s is entered
    pi = np.zeros(n_actions)
    for e in range(count):
        s = start
        total = softmax_row(theta, s, 1.0, w)
        a = sample_row(w, s, total, rng)
        ret, disc, scale, train = 0.0, 0.0, 1.0, 0.0
        t = 0
        while t < max_steps:
            j, s2, r = take_step(next_state, prob, reward, s, a, rng, trace, t)
            done = terminal[s2]
            a2, total2 = 0, 0.0
            if not done:
                total2 = softmax_row(theta, s2, 1.0, w)  # if s2 is s, w[s] is now the same and pi below still exact
                a2 = sample_row(w, s2, total2, rng)
            for b in range(n_actions):
                pi[b] = w[s, b] / total
            if critic == 0:
                # delta = R + gamma v(S') - v(S); v(S) += alpha_w delta; theta += alpha_theta I delta grad ln pi(A|S).
                delta = r + (0.0 if done else gamma * v[s2]) - v[s]
                v[s] += alpha_critic * delta
                signal = delta
            else:
                # The paper's Q critic: SARSA's TD error on Q; the actor follows the advantage
                # Q(S,A) - sum_b pi(b|S) Q(S,b).
                delta = r + (0.0 if done else gamma * q[s2, a2]) - q[s, a]
                q[s, a] += alpha_critic * delta
                baseline = 0.0
                for b in range(n_actions):
                    baseline += pi[b] * q[s, b]
                signal = q[s, a] - baseline
            step = alpha_actor * signal * (scale if discount_actor else 1.0)
            for b in range(n_actions):
                theta[s, b] += step * ((1.0 if b == a else 0.0) - pi[b])
            train += r
            task = task_reward[s, a, j]
            ret += task
            disc += scale * task
            scale *= gamma
            t += 1
            if done:
                s = s2
                break
            # The actor at s' was read before theta[s] changed: still exact unless s' is s (a bump).
            total = softmax_row(theta, s, 1.0, w) if s2 == s else total2
            s, a = s2, a2
        out_return[e], out_disc[e], out_steps[e], out_goal[e], out_train[e] = ret, disc, t, goal[s], train


SPEC = MethodSpec(
    name="actor-critic",
    params=ActorCriticParams,
    build=ActorCritic,
    summary="one-step actor-critic with a softmax actor and a V (or the paper's Q) critic (paper §2.4)",
)
