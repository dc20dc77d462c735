"""The compiled loops of mirror descent's episodes played by its softmax policy (methods/mirror_descent.py). This
module imports numba (see `model.jit`): it is imported where its kernels are about to run."""

from __future__ import annotations

import numpy as np

from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import (
    NEW_EPISODE,
    end_episode,
    first_state,
    record,
    sample_row,
    softmax_row,
    step,
    tally,
)


@njit(cache=True)
def play_softmax(model, theta, rng, max_steps, gamma, log):  # pragma: no cover - compiled
    """One episode per entry of log, acting by softmax(theta) and learning nothing."""
    w = np.zeros(theta.shape)
    for e in range(log.ret.shape[0]):
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        while t < max_steps:
            a = sample_row(w, s, softmax_row(theta, s, 1.0, w), rng)
            j, s2 = step(model, s, a, rng)
            record(log, t, s, a, j)
            acc = tally(acc, model.reward[s, a, j], model.reward[s, a, j], gamma)
            t += 1
            s = s2
            if model.terminal[s]:
                break
        end_episode(log, e, acc, t, model, s)
