"""Compiled building blocks of every method kernel: the generator, the environment step, the episode's bookkeeping,
categorical draws and random tie-breaking.

The kernel convention: a kernel takes the model as one `Model`, what it writes per episode as one `EpisodeLog`, its
hyperparameters as one NamedTuple of numbers (its module defines it), its own state arrays and the generator state,
at most 10 parameters in all; it steps with `step`, keeps the episode's returns with `tally` (from `NEW_EPISODE`)
and writes them with `end_episode`, so that its body is its method's loop and nothing else.

The generator is xoshiro256** (Blackman and Vigna) on a 4-word uint64 state array that the caller owns, so no
kernel touches global random state. Its state is seeded from ``np.random.SeedSequence`` (see `seed_state`).
Everything here also runs, more slowly and with the same numbers, under ``NUMBA_DISABLE_JIT=1``. This module imports
numba (see `jit`): it is imported only by kernel modules, where a kernel is about to run; the types and the
generator's seeding are in `arrays`, which does not.
The helpers are inlined into the kernels that call them (``inline="always"``): LLVM does not inline a call into
another cached module, and passing its array structs costs more than the few operations the helper does.
"""

from __future__ import annotations

import numpy as np

from mwurl_cli.model.arrays import NEW_EPISODE, EpisodeLog, Model  # noqa: F401 - the kernels' types
from mwurl_cli.model.jit import njit

_ROT7, _ROT45, _SHIFT17 = np.uint64(7), np.uint64(45), np.uint64(17)
_FIVE, _NINE, _SHIFT11 = np.uint64(5), np.uint64(9), np.uint64(11)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


@njit(cache=True, inline="always")
def _rotl(x, k):  # pragma: no cover - compiled
    return (x << k) | (x >> (np.uint64(64) - k))


@njit(cache=True, inline="always")
def next_u64(state):  # pragma: no cover - compiled
    """The next 64 random bits; advances `state` (4,) uint64 in place."""
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    result = _rotl(s1 * _FIVE, _ROT7) * _NINE
    t = s1 << _SHIFT17
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, _ROT45)
    state[0], state[1], state[2], state[3] = s0, s1, s2, s3
    return result


@njit(cache=True, inline="always")
def uniform(state):  # pragma: no cover - compiled
    """A uniform double in [0, 1) with 53 random bits."""
    return float(next_u64(state) >> _SHIFT11) * _TO_UNIT


@njit(cache=True, inline="always")
def randint(state, n):  # pragma: no cover - compiled
    """A uniform integer in [0, n) (n far below 2**53, so the bias is below 2**-40)."""
    return int(uniform(state) * n)


@njit(cache=True, inline="always")
def sample_outcome(prob, s, a, state):  # pragma: no cover - compiled
    """Index j of the outcome of (s, a), drawn from prob[s, a, :]."""
    u = uniform(state)
    # j = the first index whose running sum exceeds u (else the last), counted without a branch: the running sums
    # never decrease, so those <= u are a prefix. A random branch here would be mispredicted about every other step.
    j = 0
    acc = 0.0
    for k in range(prob.shape[2] - 1):
        acc += prob[s, a, k]
        j += acc <= u
    # Floating sums may leave u >= total; fall back to the last outcome with positive probability.
    while prob[s, a, j] == 0.0 and j > 0:
        j -= 1
    return j


@njit(cache=True, inline="always")
def first_state(model, state):  # pragma: no cover - compiled
    """An episode's first state: the start itself where there is one (no random number is drawn, so a maze's runs
    are what they were before start distributions), else drawn from the start distribution."""
    n = model.start.shape[0]
    if n == 1:
        return model.start[0]
    u = uniform(state) * model.start_cdf[n - 1]
    i = 0
    while i < n - 1 and model.start_cdf[i] <= u:
        i += 1
    return model.start[i]


@njit(cache=True, inline="always")
def step(model, s, a, state):  # pragma: no cover - compiled
    """One environment step from (s, a): the outcome j drawn from the model; returns (j, next state)."""
    j = sample_outcome(model.prob, s, a, state)
    return j, model.next_state[s, a, j]


@njit(cache=True, inline="always")
def record(log, t, s, a, j):  # pragma: no cover - compiled
    """Row t of the episode's trace: (state, action, outcome)."""
    log.trace[t, 0] = s
    log.trace[t, 1] = a
    log.trace[t, 2] = j


@njit(cache=True, inline="always")
def tally(acc, task, train, gamma):  # pragma: no cover - compiled
    """The bookkeeping `acc` (see NEW_EPISODE) after a step with reward `task` (the maze's) and `train` (learnt)."""
    ret, disc, scale, learnt = acc
    return ret + task, disc + scale * task, scale * gamma, learnt + train


@njit(cache=True, inline="always")
def end_episode(log, e, acc, t, model, s):  # pragma: no cover - compiled
    """Write episode e's returns, its t steps and whether it ended (in state s) at a goal."""
    log.ret[e] = acc[0]
    log.disc[e] = acc[1]
    log.steps[e] = t
    log.goal[e] = model.goal[s]
    log.train[e] = acc[3]


@njit(cache=True, inline="always")
def argmax_random_tie(table, row, state):  # pragma: no cover - compiled
    """Index of the largest entry of table[row] (2-D table), ties broken uniformly at random."""
    best = table[row, 0]
    arg = 0
    ties = 1
    for i in range(1, table.shape[1]):
        v = table[row, i]
        if v > best:
            best = v
            arg = i
            ties = 1
        elif v == best:
            ties += 1
            if randint(state, ties) == 0:
                arg = i
    return arg


@njit(cache=True, inline="always")
def epsilon_greedy(q, s, eps, state):  # pragma: no cover - compiled
    """With probability eps a uniformly random action, else a greedy one of q[s] (ties at random)."""
    if uniform(state) < eps:
        return randint(state, q.shape[1])
    return argmax_random_tie(q, s, state)


@njit(cache=True, inline="always")
def max_row(table, row):  # pragma: no cover - compiled
    """max(table[row]) of a 2-D table, without making a view of the row."""
    m = table[row, 0]
    for i in range(1, table.shape[1]):
        if table[row, i] > m:
            m = table[row, i]
    return m


@njit(cache=True, inline="always")
def softmax_row(table, row, scale, out):  # pragma: no cover - compiled
    """Fill out[row] with exp(x - max(x)) for x = scale * table[row] (scale > 0) and return their sum: the softmax of
    x, left unnormalized. Both tables are (S, A); scale * max(row) is max(x) exactly, as rounding is monotone."""
    m = scale * max_row(table, row)
    total = 0.0
    for i in range(table.shape[1]):
        out[row, i] = np.exp(scale * table[row, i] - m)
        total += out[row, i]
    return total


@njit(cache=True, inline="always")
def sample_row(w, row, total, state):  # pragma: no cover - compiled
    """An index drawn with probability w[row, i] / total (w from `softmax_row`, or any non-negative weights)."""
    u = uniform(state) * total
    # The first index whose running sum exceeds u (else the last), without a branch, as in `sample_outcome`.
    i = 0
    acc = 0.0
    for k in range(w.shape[1] - 1):
        acc += w[row, k]
        i += acc <= u
    return i
