"""§2.4 actor-critic: Sutton & Barto's one-step actor-critic (§13.5), softmax actor, V or the paper's Q critic."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mwurl_cli.methods.base import Method, MethodSpec, Setting, episode_log, model_of
from mwurl_cli.methods.mwu import softmax_rows
from mwurl_cli.model.arrays import seed_state
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP
from mwurl_cli.params import Check, param

CRITICS = {"v": 0, "q": 1}


@dataclass(frozen=True)
class ActorCriticParams:
    """Hyperparameters of tabular one-step actor-critic."""

    alpha_actor: float = param(0.1, "step size of the softmax preferences theta(s, a)", Check(0.0, None, lo_open=True))
    alpha_critic: float = param(0.2, "step size of the critic V(s) (or Q(s, a))", Check(0.0, 1.0, lo_open=True))
    critic: str = param(
        "v",
        "v: TD error delta = r + gamma V(s') - V(s) drives the actor; q: the paper's Q critic (SARSA) with advantage "
        "Q - sum_a pi Q",
        Check(choices=tuple(CRITICS)),
    )
    discount_actor: bool = param(True, "scale the actor's step by gamma^t, as in Sutton & Barto's pseudo-code", Check())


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
        compiled = kernel_module("mwurl_cli.methods.kernels.actor_critic")

        p, setting = self.params, self.setting
        h = ACHyper(
            p.alpha_actor, p.alpha_critic, CRITICS[p.critic], p.discount_actor, setting.gamma, setting.max_steps
        )
        out, log = episode_log(count, self.trace)
        compiled.run_actor_critic(model_of(self.mdp), self.train_reward, self.theta, self.v, self.q, self.rng, h, log)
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


SPEC = MethodSpec(
    name="actor-critic",
    params=ActorCriticParams,
    build=ActorCritic,
    summary="one-step actor-critic with a softmax actor and a V (or the paper's Q) critic (paper §2.4)",
    colour="#DDAA33",  # sand, darkened for lines on white (Paul Tol's muted scheme)
)
