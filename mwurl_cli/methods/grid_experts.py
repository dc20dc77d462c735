"""§4.2 grid-based experts: one expert per (state, action), believers and non-believers, n-step window losses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from mwurl_cli.kernels import max_row, sample_outcome, sample_row, seed_state, softmax_row
from mwurl_cli.mdp import TabularMDP
from mwurl_cli.methods.base import MethodSpec, Setting, episode_buffers
from mwurl_cli.mwu import RULES, log_factor, max_min_loss, softmax_rows
from mwurl_cli.params import Check, param

DIAGNOSTICS = ("episode", "metric", "value")


@dataclass(frozen=True)
class GridExpertsParams:
    """Hyperparameters of grid-based experts."""

    eta: float = param(
        0.1,
        "MWU learning rate in (0, 1); the theorem of §3 assumes eta <= 1/2",
        Check("float", 0.0, 1.0, lo_open=True, hi_open=True),
    )
    n: int = param(
        5,
        "window: the loss of (s_t, a_t) uses G = r_t + ... + r_{t+n-1}, applied n steps later",
        Check("int", 1, 10_000_000),
    )
    update: str = param(
        "linear", "linear: w(1 -/+ eta l) as in the paper; exp: w exp(-/+ eta l)", Check("str", choices=tuple(RULES))
    )


class GridExperts:
    """Log-weights logw (S, A), per-state running min/max of window sums R_min, R_max (S,), and the generator."""

    def __init__(self, mdp: TabularMDP, params: GridExpertsParams, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.logw = np.zeros((mdp.n_states, mdp.n_actions))
        self.r_min = np.full(mdp.n_states, np.inf)
        self.r_max = np.full(mdp.n_states, -np.inf)
        self.rng = seed_state(seq)
        #: The last episode's states, actions and rewards (max_steps,), for inspection and tests.
        self.trace = (
            np.zeros(setting.max_steps, dtype=np.int64),
            np.zeros(setting.max_steps, dtype=np.int64),
            np.zeros(setting.max_steps),
        )
        self._rows: list[tuple] = []  # (first episode, entropy (n,), share (n,)) per call

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        m, p = self.mdp, self.params
        out = episode_buffers(count)
        entropy = np.zeros(count)
        share = np.zeros(count)
        run_grid_experts(
            m.next_state,
            m.prob,
            m.reward,
            m.terminal,
            m.goal,
            m.start,
            self.logw,
            self.r_min,
            self.r_max,
            self.rng,
            p.eta,
            p.n,
            RULES[p.update],
            self.setting.gamma,
            self.setting.max_steps,
            count,
            out["return"],
            out["discounted_return"],
            out["steps"],
            out["goal"],
            out["train_return"],
            entropy,
            share,
            *self.trace,
        )
        self._rows.append((first, entropy, share))  # made into rows by drain_logs
        return out

    def policy(self) -> np.ndarray:
        """Actions in proportion to the weights of the state's experts."""
        return softmax_rows(self.logw)

    def drain_logs(self) -> dict[str, tuple[tuple[str, ...], list[tuple]]]:
        rows = []
        for first, entropy, share in self._rows:
            for i, (h, f) in enumerate(zip(entropy.tolist(), share.tolist(), strict=True)):
                rows += [(first + i, "entropy", h), (first + i, "signal_share", f)]
        self._rows = []
        return {"diagnostics.csv": (DIAGNOSTICS, rows)}


@njit(cache=True, inline="always")
def _apply(logw, r_min, r_max, s, a, g, eta, rule):  # pragma: no cover - compiled
    """§4.2's update of state s's experts for window sum g: R_min, R_max first, then l, believer a and the others."""
    r_min[s] = min(r_min[s], g)
    r_max[s] = max(r_max[s], g)
    loss = max_min_loss(g, r_min[s], r_max[s])  # 0 while max == min (the first visit); R_max > R_min: a signal
    # Believer: w (1 - eta l); non-believers: w (1 + eta l), i.e. the loss -l.
    believer, others = log_factor(loss, eta, rule), log_factor(-loss, eta, rule)
    for b in range(logw.shape[1]):
        logw[s, b] += believer if b == a else others


@njit(cache=True)
def run_grid_experts(
    next_state,
    prob,
    reward,
    terminal,
    goal,
    start,
    logw,
    r_min,
    r_max,
    rng,
    eta,
    n,
    rule,
    gamma,
    max_steps,
    count,
    out_return,
    out_disc,
    out_steps,
    out_goal,
    out_train,
    out_entropy,
    out_share,
    trace_s,
    trace_a,
    trace_r,
):  # pragma: no cover - compiled
    """Run `count` episodes; a window never crosses an episode end (pending updates are flushed with truncated sums)."""
    win_s = np.zeros(n, dtype=np.int64)
    win_a = np.zeros(n, dtype=np.int64)
    win_r = np.zeros(n)
    visited = np.zeros(logw.shape[0], dtype=np.bool_)
    # exp(logw[s] - max) and its sum, kept until state s's experts are next updated.
    cache_w = np.zeros(logw.shape)
    cache_total = np.zeros(logw.shape[0])
    cache_ok = np.zeros(logw.shape[0], dtype=np.bool_)
    live = 0
    for s in range(logw.shape[0]):
        if not terminal[s]:
            live += 1
    for e in range(count):
        s = start
        ret, disc, scale = 0.0, 0.0, 1.0
        visited[:] = False
        t = 0
        while t < max_steps:
            if not cache_ok[s]:
                cache_total[s] = softmax_row(logw, s, 1.0, cache_w)
                cache_ok[s] = True
            a = sample_row(cache_w, s, cache_total[s], rng)
            j = sample_outcome(prob, s, a, rng)
            r = reward[s, a, j]
            k = t % n
            win_s[k] = s
            win_a[k] = a
            win_r[k] = r
            trace_s[t] = s
            trace_a[t] = a
            trace_r[t] = r
            visited[s] = True
            ret += r
            disc += scale * r
            scale *= gamma
            t += 1
            if t >= n:  # the window that started at t - n is complete: G = r_{t-n} + ... + r_{t-1}
                k0 = t % n
                g = 0.0
                for i in range(n):
                    g += win_r[i]
                _apply(logw, r_min, r_max, win_s[k0], win_a[k0], g, eta, rule)
                cache_ok[win_s[k0]] = False
            s = next_state[s, a, j]
            if terminal[s]:
                break
        # Flush the windows still open, oldest first, each with the rewards it saw before the episode ended.
        for i in range(max(0, t - n + 1), t):
            g = 0.0
            for u in range(i, t):
                g += win_r[u % n]
            _apply(logw, r_min, r_max, win_s[i % n], win_a[i % n], g, eta, rule)
            cache_ok[win_s[i % n]] = False
        out_return[e], out_disc[e], out_steps[e], out_goal[e] = ret, disc, t, goal[s]
        out_train[e] = ret
        h, cnt = 0.0, 0
        for v in range(logw.shape[0]):
            if visited[v]:
                if not cache_ok[v]:
                    cache_total[v] = softmax_row(logw, v, 1.0, cache_w)
                    cache_ok[v] = True
                # H = -sum_b p_b log p_b with p_b = w_b / T and log w_b = logw[v, b] - max: one log per state.
                m = max_row(logw, v)
                acc = 0.0
                for b in range(logw.shape[1]):
                    acc += cache_w[v, b] * (logw[v, b] - m)
                h += np.log(cache_total[v]) - acc / cache_total[v]
                cnt += 1
        out_entropy[e] = h / max(cnt, 1)
        signaled = 0
        for v in range(r_min.shape[0]):
            signaled += r_max[v] > r_min[v]  # never for a terminal state, which is never acted in
        out_share[e] = signaled / max(live, 1)


SPEC = MethodSpec(
    name="grid-experts",
    params=GridExpertsParams,
    build=GridExperts,
    summary="one MWU expert per (state, action), believers vs non-believers on n-step reward windows (paper §4.2)",
)
