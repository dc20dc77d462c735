"""§4.2 grid-based experts: one expert per (state, action), believers and non-believers, n-step window losses."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mwurl_cli.methods.base import DIAGNOSTICS, Method, MethodSpec, Setting, episode_log, model_of
from mwurl_cli.methods.mwu import RULES, eta_warnings, softmax_rows
from mwurl_cli.model.arrays import seed_state
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP
from mwurl_cli.params import Check, param


@dataclass(frozen=True)
class GridExpertsParams:
    """Hyperparameters of grid-based experts."""

    eta: float = param(
        0.1,
        "MWU learning rate in (0, 1); the theorem of §3 assumes eta <= 1/2",
        Check(0.0, 1.0, lo_open=True, hi_open=True),
    )
    n: int = param(
        5,
        "window: the loss of (s_t, a_t) uses G = r_t + ... + r_{t+n-1}, applied n steps later",
        Check(1, 10_000_000),
    )
    update: str = param(
        "linear", "linear: w(1 -/+ eta l) as in the paper; exp: w exp(-/+ eta l)", Check(choices=tuple(RULES))
    )


class GridExperts(Method):
    """Log-weights logw (S, A), per-state running min/max of window sums R_min, R_max (S,), and the generator."""

    def __init__(self, mdp: TabularMDP, params: GridExpertsParams, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.logw = np.zeros((mdp.n_states, mdp.n_actions))
        self.r_min = np.full(mdp.n_states, np.inf)
        self.r_max = np.full(mdp.n_states, -np.inf)
        self.rng = seed_state(seq)
        #: The last episode as rows (state, action, outcome), its first out["steps"][-1] rows.
        self.trace = np.zeros((setting.max_steps, 3), dtype=np.int64)
        self._rows: list[tuple] = []  # (first episode, entropy (n,), share (n,)) per call

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        compiled = kernel_module("mwurl_cli.methods.kernels.grid_experts")

        p, setting = self.params, self.setting
        h = GridHyper(p.eta, p.n, RULES[p.update], setting.gamma, setting.max_steps)
        out, log = episode_log(count, self.trace)
        entropy, share = np.zeros(count), np.zeros(count)
        compiled.run_grid_experts(
            model_of(self.mdp), self.logw, self.r_min, self.r_max, self.rng, h, log, entropy, share
        )
        self._rows.append((first, entropy, share))  # made into rows by drain_logs
        return out

    def policy(self) -> np.ndarray:
        """Actions in proportion to the weights of the state's experts."""
        return softmax_rows(self.logw)

    def drain_logs(self) -> dict[str, list[tuple]]:
        rows = []
        for first, entropy, share in self._rows:
            for i, (h, f) in enumerate(zip(entropy.tolist(), share.tolist(), strict=True)):
                rows += [(first + i, "entropy", h), (first + i, "signal_share", f)]
        self._rows = []
        return {DIAGNOSTICS.file: rows}


class GridHyper(NamedTuple):
    """Grid experts' numbers as the kernel takes them (rule: mwu.LINEAR or mwu.EXP)."""

    eta: float
    n: int
    rule: int
    gamma: float
    max_steps: int


SPEC = MethodSpec(
    name="grid-experts",
    params=GridExpertsParams,
    build=GridExperts,
    summary="one MWU expert per (state, action), believers vs non-believers on n-step reward windows (paper §4.2)",
    colour="#117733",  # green (Paul Tol's muted scheme)
    logs=(DIAGNOSTICS,),
    warnings=eta_warnings,
)
