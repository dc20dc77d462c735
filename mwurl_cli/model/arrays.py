"""The model, an episode's log and a generator's state as the kernels take them: NamedTuples of plain arrays, built
by the methods and the runner without importing numba (the kernels that read them are in `kernels`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def seed_state(seq: np.random.SeedSequence) -> np.ndarray:
    """A fresh generator state (4,) uint64 drawn from `seq`; never all zero."""
    state = seq.generate_state(4, dtype=np.uint64)
    if not state.any():  # pragma: no cover - probability 2**-256
        state[0] = 1
    return state


class Model(NamedTuple):
    """The model as the kernels read it (see `mdp.TabularMDP`): outcomes j of each (s, a) with their next state,
    probability and the maze's own reward (returns are logged in it); terminal and goal flags; the start states and
    the running sums of their probabilities (see `first_state`)."""

    next_state: np.ndarray  # (S, A, K) int64
    prob: np.ndarray  # (S, A, K)
    reward: np.ndarray  # (S, A, K)
    terminal: np.ndarray  # (S,) bool
    goal: np.ndarray  # (S,) bool
    start: np.ndarray  # (n,) int64
    start_cdf: np.ndarray  # (n,) running sums of the start probabilities


class EpisodeLog(NamedTuple):
    """What a kernel writes for episode e of its call (arrays of the call's length), and the last episode's trace
    (max_steps, 3): rows (state, action, outcome), its first steps[-1] rows; a person's session replays it."""

    ret: np.ndarray  # return in the maze's reward
    disc: np.ndarray  # discounted return
    steps: np.ndarray  # int64
    goal: np.ndarray  # int8: the episode ended at a goal
    train: np.ndarray  # return in the reward the method learns from
    trace: np.ndarray  # (max_steps, 3) int64


#: The bookkeeping of an episode as it starts: (return, discounted return, discount scale, training return).
NEW_EPISODE = (0.0, 0.0, 1.0, 0.0)
