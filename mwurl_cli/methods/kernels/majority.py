"""The compiled loops of weighted majority's and halving's votes, step by step (methods/majority.py). This module
imports numba (see `model.jit`): it is imported where its kernels are about to run."""

from __future__ import annotations

import math

import numpy as np

from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import NEW_EPISODE, end_episode, first_state, randint, step, tally


@njit(cache=True)
def _vote(scores, s, rng):  # pragma: no cover - compiled
    """The action of highest score in row s of scores (S, A), ties (within TIE, relative) at random."""
    best = scores[s, 0]
    for a in range(1, scores.shape[1]):
        if scores[s, a] > best:
            best = scores[s, a]
    ties = 0
    for a in range(scores.shape[1]):
        if scores[s, a] >= best * (1 - 1e-9):
            ties += 1
    pick = randint(rng, ties) if ties > 1 else 0
    for a in range(scores.shape[1]):
        if scores[s, a] >= best * (1 - 1e-9):
            if pick == 0:
                return a
            pick -= 1
    return 0


@njit(cache=True)
def play_factored(model, right, n, h, rng, log, counts, stats):  # pragma: no cover - compiled
    """Episodes of majority play with the factored weights (n (S,): updates per state), one per entry of log;
    counts[e] the mistakes so far after episode e, stats[0] the mistakes carried across calls."""
    n_actions = right.shape[1]
    scores = np.zeros((right.shape[0], n_actions))
    for e in range(log.ret.shape[0]):
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        while t < h.max_steps:
            for a in range(n_actions):  # Algorithm 1, line 4: the weight behind each action, here by state alone
                scores[s, a] = 1.0 if right[s, a] else math.exp(n[s] * h.log_beta)
            a = _vote(scores, s, rng)
            stats[0] += not right[s, a]
            n[s] += 1  # line 5: every expert wrong in s is multiplied by beta
            j, s2 = step(model, s, a, rng)
            acc = tally(acc, model.reward[s, a, j], model.reward[s, a, j], h.gamma)
            s = s2
            t += 1
            if model.terminal[s]:
                break
        end_episode(log, e, acc, t, model, s)
        counts[e] = stats[0]


@njit(cache=True)
def play_enumerated(model, right, logw, hp, rng, log, counts, stats):  # pragma: no cover - compiled
    """Episodes of majority play over every policy's log-weight logw (N,); hp = (hyper, position (S,): a live
    state's k, policy i playing (i // A^k) % A there); counts and stats as in `play_factored`."""
    h, position = hp
    n_states, n_actions = right.shape
    scores = np.zeros((n_states, n_actions))
    for e in range(log.ret.shape[0]):
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        while t < h.max_steps:
            k = position[s]
            top = np.max(logw)
            scale = n_actions**k
            for a in range(n_actions):
                scores[s, a] = 0.0
            for i in range(logw.shape[0]):  # Algorithm 1, line 4: sum the weights behind each action
                scores[s, (i // scale) % n_actions] += math.exp(logw[i] - top)
            a = _vote(scores, s, rng)
            stats[0] += not right[s, a]
            for i in range(logw.shape[0]):  # line 5: multiply every expert whose action in s is wrong by beta
                if not right[s, (i // scale) % n_actions]:
                    logw[i] += h.log_beta
            j, s2 = step(model, s, a, rng)
            acc = tally(acc, model.reward[s, a, j], model.reward[s, a, j], h.gamma)
            s = s2
            t += 1
            if model.terminal[s]:
                break
        end_episode(log, e, acc, t, model, s)
        counts[e] = stats[0]
