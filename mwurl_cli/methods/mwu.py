"""The multiplicative weight rules of §3 on log-weights, and the max-min scaling of §4 that makes their losses.

Weights are kept as log-weights: the plain weights of a long run underflow to an absorbing 0 within about a thousand
rounds. The rules themselves are compiled with numba and callable from numpy code and from the method kernels alike;
`regret_bound`, `eta_warnings` and `softmax_rows` are plain Python and numpy.
`rule` is LINEAR (Algorithm 2, w <- w (1 - eta m)) or EXP (Hedge, w <- w exp(-eta m)).
"""

from __future__ import annotations

from typing import Any

import numpy as np

LINEAR, EXP = 0, 1
RULES = {"linear": LINEAR, "exp": EXP}


def regret_bound(abs_loss_sum: float, eta: float, log_n_experts: float) -> float:
    """Arora-Hazan-Kale Theorem 2.1's bound on sum_t p_t.m_t - sum_t m_t(i): eta sum_t |m_t(i)| + ln N / eta.

    Takes ln N, since N = |A|^L overflows a float for mazes of a few hundred cells."""
    return eta * abs_loss_sum + log_n_experts / eta


def eta_warnings(params: Any) -> list[tuple[str, str]]:
    """The linear rule's theorem needs eta <= 1/2: a warning (parameter, message) for a method's params past it."""
    if params.eta > 0.5 and params.update == "linear":
        return [
            (
                "eta",
                f"= {params.eta:g} is above 1/2, where the regret bound of the linear rule (AHK Theorem "
                "2.1, the paper's Theorem 1) no longer holds; update: exp keeps its bound up to 1",
            )
        ]
    return []


def softmax_rows(logw: np.ndarray) -> np.ndarray:
    """Row-wise probabilities of log-weights (S, A): each state's experts normalized on their own."""
    p = np.exp(logw - logw.max(axis=1, keepdims=True))
    return p / p.sum(axis=1, keepdims=True)
