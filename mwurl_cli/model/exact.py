"""The exact evaluation's compiled loops (`mdp.evaluate_policy`, `optimal_values`, `greedy_policy` call them): a
policy's finite-horizon values and success probabilities by backward induction, the optimum, the greedy policy of
Q. This module imports numba (see `jit`): `mdp` imports it where an evaluation is about to run."""

from __future__ import annotations

import math

import numpy as np

from mwurl_cli.model.jit import njit


@njit(cache=True)
def evaluate_whole(
    next_state, weight, r_pi, terminal, goal, gamma, horizon, with_success
):  # pragma: no cover - compiled
    """`evaluate_policy` in one compiled call (values and success probabilities), for a kernel that evaluates a
    policy inside its own loop (policy-experts' q-pi signal, whose sizes are bounded for it)."""
    outcomes = kept_outcomes(next_state, weight, gamma)
    arrays = start_arrays(goal, with_success)
    _, arrays = induction(outcomes, r_pi, terminal, arrays, with_success, 0, horizon)
    return arrays[0], arrays[1]


@njit(cache=True)
def kept_outcomes(next_state, weight, gamma):  # pragma: no cover - compiled
    """Only the outcomes the policy can produce, in their order (a greedy policy has 3 of 12): the same sums. Per
    state, their count, next states, weights and weights times gamma."""
    n, m = weight.shape
    count = np.zeros(n, dtype=np.int64)
    target = np.zeros((n, m), dtype=np.int64)
    w = np.zeros((n, m))
    gw = np.zeros((n, m))
    for s in range(n):
        for j in range(m):
            if weight[s, j] != 0.0:
                target[s, count[s]] = next_state[s, j]
                w[s, count[s]] = weight[s, j]
                gw[s, count[s]] = gamma * weight[s, j]
                count[s] += 1
    return count, target, w, gw


@njit(cache=True)
def start_arrays(goal, with_success):  # pragma: no cover - compiled
    """(values, success probabilities, and their next-step buffers) at the horizon's end: 0, and 1 at a goal."""
    n = goal.shape[0]
    p = np.zeros(n)
    for s in range(n):
        p[s] = 1.0 if goal[s] and with_success else 0.0
    return np.zeros(n), p, np.zeros(n), p.copy()


@njit(cache=True)
def induction(outcomes, r_pi, terminal, arrays, with_success, first, last):  # pragma: no cover - compiled
    """Steps first .. last - 1 of the backward induction from `arrays` = (v, p, v_new, p_new); (settled, arrays).

    Each step is a function of the last one alone, so once a step leaves every number bitwise as it was, all later
    steps would too: stop there (a policy that reaches the goal settles long before a long horizon). Exact. The
    values' sums are the same whether the probabilities (all 0 without with_success) are computed beside them."""
    count, target, w, gw = outcomes
    v, p, v_new, p_new = arrays
    n = count.shape[0]
    for it in range(first, last):
        for s in range(n):
            if terminal[s]:
                continue
            acc_v = r_pi[s]
            acc_p = 0.0
            for j in range(count[s]):
                t = target[s, j]
                acc_v += gw[s, j] * v[t]
                if with_success:
                    acc_p += w[s, j] * p[t]
            v_new[s] = acc_v
            p_new[s] = acc_p
        v, v_new = v_new, v
        p, p_new = p_new, p
        if it % 4 == 3 and settled(v, v_new, p, p_new):
            return True, (v, p, v_new, p_new)
    return False, (v, p, v_new, p_new)


@njit(cache=True)
def settled(v, v_old, p, p_old):  # pragma: no cover - compiled
    """Whether a step left every value and probability bitwise as it was (0.0 and -0.0 differ: they print
    differently); stops at the first difference, which comes at once while the values still move."""
    for s in range(v.shape[0]):
        a, b, c, d = v[s], v_old[s], p[s], p_old[s]
        if a != b or c != d or (a == 0.0 and math.copysign(1.0, a) != math.copysign(1.0, b)):
            return False
        if c == 0.0 and math.copysign(1.0, c) != math.copysign(1.0, d):
            return False
    return True


@njit(cache=True)
def optimal_steps(next_state, prob, reward, terminal, gamma, arrays, steps):  # pragma: no cover - compiled
    """`steps` steps of the optimum's backward induction from arrays = (v, v_new, q); (v, v_new) after them, q of
    the last step in place."""
    v, v_new, q = arrays
    n, a_count, k_count = prob.shape
    for _ in range(steps):
        for s in range(n):
            if terminal[s]:
                continue
            best = -np.inf
            for a in range(a_count):
                acc = 0.0
                for k in range(k_count):
                    pr = prob[s, a, k]
                    if pr != 0.0:
                        acc += pr * (reward[s, a, k] + gamma * v[next_state[s, a, k]])
                q[s, a] = acc
                if acc > best:
                    best = acc
            v_new[s] = best
        v, v_new = v_new, v
    return v, v_new


@njit(cache=True, error_model="numpy")
def greedy(q):  # pragma: no cover - compiled
    n, m = q.shape
    out = np.zeros((n, m))
    for s in range(n):
        best = q[s, 0]
        for a in range(1, m):
            x = q[s, a]
            if x != x:  # numpy's max is NaN where any entry is: nothing equals it, 0 / 0 in every entry
                best = x
                break
            if x > best:
                best = x
        count = 0
        for a in range(m):
            if q[s, a] == best:
                count += 1
        for a in range(m):
            out[s, a] = (1.0 if q[s, a] == best else 0.0) / count
    return out
