"""Exact policy mirror descent: one Hedge per state, every state updated at every iteration with the exact Q of the
current policy. This is softmax natural policy gradient (Agarwal, Kakade, Lee & Mahajan 2021, §5.3):

    pi_{t+1}(a|s) = pi_t(a|s) exp(eta A_t(s, a) / (1 - gamma)) / Z_t(s),   pi_0 uniform,

with A_t the exact infinite-horizon discounted advantage of pi_t. Their Theorem 16 bounds the gap at the start
distribution rho after t updates, for rewards in [0, 1], by log|A| / (eta t) + 1 / ((1 - gamma)^2 t). A maze's
rewards lie in [r_min, r_max] (0 counted in: a terminal state loops on reward 0); mapped affinely onto [0, 1] the
same run is the update with step eta (r_max - r_min), so the bound in the maze's own units is

    V*(rho) - V_t(rho) <= log|A| / (eta t) + (r_max - r_min) / ((1 - gamma)^2 t),

logged with the gap after every update (mirror.csv). Beside §4.1's policy experts it is the principled form of
their idea: §4.1 updates only the states a round visited, with a heuristic loss; this updates every state with the
exact advantage, and converges at the theorem's rate. Each episode of the run is one update, after an episode
played by the current policy (its returns are the episode's row). The updates need no sampling, so every seed
learns the same policies; the seeds differ only in the episodes played.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.methods.base import FigureSpec, Log, Method, MethodSpec, Setting, episode_log, model_of
from mwurl_cli.methods.mwu import softmax_rows
from mwurl_cli.model.arrays import seed_state
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP
from mwurl_cli.params import Check, param

#: One row per update: V*(rho) - V_t(rho) after it, and Theorem 16's bound at t.
MIRROR = Log("mirror.csv", (("iteration", "int"), ("episode", "int"), ("gap", "float"), ("bound", "float")))
#: The exact evaluation solves a dense S x S system at every update: beyond this many states it would take seconds.
MAX_STATES = 2000


@dataclass(frozen=True)
class MirrorDescentParams:
    """The step size of exact policy mirror descent."""

    eta: float = param(
        1.0,
        "step size: pi(a|s) is multiplied by exp(eta A(s, a) / (1 - gamma)) in every state at every update",
        Check(0.0, None, lo_open=True),
    )


def exact_q(mdp: TabularMDP, policy: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """The infinite-horizon discounted V (S,) and Q (S, A) of a stochastic policy, by one linear solve of
    (I - gamma P_pi) V = r_pi (gamma < 1; a terminal state loops on reward 0)."""
    n = mdp.n_states
    weight = policy[:, :, None] * mdp.prob
    rows = np.broadcast_to(np.arange(n)[:, None, None], mdp.next_state.shape)
    p_pi = np.bincount((rows * n + mdp.next_state).ravel(), weights=weight.ravel(), minlength=n * n).reshape(n, n)
    v = np.linalg.solve(np.eye(n) - gamma * p_pi, (weight * mdp.reward).sum(axis=(1, 2)))
    return v, np.einsum("saj,saj->sa", mdp.prob, mdp.reward + gamma * v[mdp.next_state])


def optimal_v(mdp: TabularMDP, gamma: float) -> np.ndarray:
    """V* (S,) exactly, by policy iteration with exact solves (it stops when no state's greedy action improves)."""
    actions = np.zeros(mdp.n_states, dtype=np.int64)
    while True:
        v, q = exact_q(mdp, np.eye(mdp.n_actions)[actions], gamma)
        better = q.max(axis=1) > q[np.arange(mdp.n_states), actions] + 1e-12 * (1.0 + np.abs(v))
        if not better.any():
            return v
        actions = np.where(better, q.argmax(axis=1), actions)


def reward_range(mdp: TabularMDP) -> float:
    """r_max - r_min over the transitions that can happen, 0 included (the terminal loops)."""
    possible = mdp.reward[mdp.prob > 0]
    return float(max(possible.max(initial=0.0), 0.0) - min(possible.min(initial=0.0), 0.0))


class MirrorDescent(Method):
    """Logits theta (S, A) of pi = softmax(theta), the update count, V* and the bound's constants."""

    derived = ("v_star",)

    def __init__(self, mdp: TabularMDP, params: MirrorDescentParams, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.theta = np.zeros((mdp.n_states, mdp.n_actions))
        self.rng = seed_state(seq)
        self.iteration = 0
        self.v_star = optimal_v(mdp, setting.gamma)
        self.trace = np.zeros((setting.max_steps, 3), dtype=np.int64)
        self._rows: list[tuple] = []

    def bound(self, t: int) -> float:
        """Theorem 16 in the maze's units after t updates."""
        g = self.setting.gamma
        return math.log(self.mdp.n_actions) / (self.params.eta * t) + reward_range(self.mdp) / ((1 - g) ** 2 * t)

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        compiled = kernel_module("mwurl_cli.methods.kernels.mirror_descent")

        out = {}
        for e in range(count):
            played, log = episode_log(1, self.trace)
            compiled.play_softmax(
                model_of(self.mdp), self.theta, self.rng, self.setting.max_steps, self.setting.gamma, log
            )
            for key, value in played.items():
                out.setdefault(key, np.zeros(count, dtype=value.dtype))[e] = value[0]
            self._update(first + e)
        return out

    def _update(self, episode: int) -> None:
        g = self.setting.gamma
        v, q = exact_q(self.mdp, self.policy(), g)
        self.theta += self.params.eta / (1 - g) * (q - v[:, None])
        self.theta -= self.theta.max(axis=1, keepdims=True)  # the same policy; logits kept near 0
        self.iteration += 1
        after, _ = exact_q(self.mdp, self.policy(), g)
        gap = self.mdp.from_start(self.v_star) - self.mdp.from_start(after)
        self._rows.append((self.iteration, episode, gap, self.bound(self.iteration)))

    def policy(self) -> np.ndarray:
        return softmax_rows(self.theta)

    def drain_logs(self) -> dict[str, list[tuple]]:
        rows, self._rows = self._rows, []
        return {MIRROR.file: rows}


def draw_gap(mirror: dict[str, np.ndarray], ax: Any, colour: str, params: dict[str, Any]) -> None:
    """V*(rho) - V_t(rho) against Theorem 16's bound, both on a log scale (the updates are the same in every seed)."""
    first = mirror["seed"] == np.unique(mirror["seed"])[0]
    t = mirror["iteration"][first]
    ax.plot(t, np.maximum(mirror["gap"][first], 1e-16), color=colour, label="V*(rho) - V_t(rho)")
    ax.plot(
        t,
        mirror["bound"][first],
        color="0.35",
        ls=(0, (4, 2)),
        label="AKLM Thm 16: log|A|/(eta t) + range/((1-gamma)^2 t)",
    )
    ax.set(xscale="log", yscale="log", xlabel="update t", ylabel="gap at the start (floor 1e-16)")
    ax.grid(True)
    ax.legend(loc="upper right", fontsize=6)


def refuse(params: MirrorDescentParams, setting: Setting) -> list[tuple[str, str]]:
    """The theorem and the exact evaluation need gamma < 1, whatever the maze."""
    if setting.gamma >= 1.0:
        return [
            (
                "gamma",
                f"is {setting.gamma:g}; mirror-descent needs gamma < 1 (its exact values and Theorem 16's "
                "bound are discounted)",
            )
        ]
    return []


#: The most the logits may move over a run: eta (r_max - r_min) / (1 - gamma)^2 per update, times the updates.
LOGITS_MAX = 1e300


def check(mdp: TabularMDP, params: MirrorDescentParams, setting: Setting, source: str) -> None:
    """A model small enough to solve densely, and a step the logits can take for a whole run without overflowing
    (an infinite step turns them into NaN)."""
    if setting.gamma < 1.0:
        drift = params.eta * reward_range(mdp) / (1 - setting.gamma) ** 2 * setting.episodes
        if not drift <= LOGITS_MAX:
            raise MwurlError(
                f"{source}methods.mirror-descent.eta: eta (r_max - r_min) / (1 - gamma)^2 x episodes = {drift:.3g} "
                f"could overflow the logits (at most {LOGITS_MAX:g}); a smaller eta, or gamma further from 1"
            )
    if mdp.n_states > MAX_STATES:
        raise MwurlError(
            f"{source}mirror-descent solves for the exact values of {mdp.n_states} states at every update; "
            f"at most {MAX_STATES}"
        )


SPEC = MethodSpec(
    name="mirror-descent",
    params=MirrorDescentParams,
    build=MirrorDescent,
    summary="exact policy mirror descent (softmax NPG): a Hedge per state, every state, exact Q (AKLM 2021 Thm 16)",
    colour="#999933",  # olive (Paul Tol's muted scheme)
    check=check,
    refuse=refuse,
    logs=(MIRROR,),
    figures=(FigureSpec("gap", MIRROR.file, "gap vs Theorem 16's bound", draw_gap),),
)
