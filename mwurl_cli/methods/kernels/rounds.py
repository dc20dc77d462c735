"""The compiled loops of policy experts' rounds simulated with their weights held (methods/rounds.py). This module
imports numba (see `model.jit`): it is imported where its kernels are about to run."""

from __future__ import annotations

import numpy as np

from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import first_state, sample_row, softmax_row, step, uniform


@njit(cache=True)
def simulate_rounds(model, law, rng, out):  # pragma: no cover - compiled
    """One episode of the round process per row of out: (discounted return, reached a goal)."""
    n_states, n_actions = law.G.shape
    actions = np.full(n_states, -1, dtype=np.int64)
    drawn = np.zeros(min(law.n, law.max_steps), dtype=np.int64)  # the states given an action this round
    w = np.zeros(law.G.shape)
    c = law.cumulative
    k = 0
    for e in range(out.shape[0]):
        s, t, ret, scale, expert = first_state(model, rng), 0, 0.0, 1.0, 0
        while t < law.max_steps and not model.terminal[s]:
            if t % law.n == 0:
                for i in range(k):  # a new round forgets its actions: only those it drew (not every state's)
                    actions[drawn[i]] = -1
                k = 0
                if not law.factored:
                    expert = min(np.searchsorted(c, uniform(rng) * c[-1], side="right"), c.shape[0] - 1)
            if actions[s] < 0:
                drawn[k] = s
                k += 1
                if law.factored:
                    actions[s] = sample_row(w, s, softmax_row(law.G, s, law.eta, w), rng)
                else:
                    actions[s] = (expert // n_actions ** law.live_pos[s]) % n_actions
            j, s2 = step(model, s, actions[s], rng)
            ret += scale * model.reward[s, actions[s], j]
            scale *= law.gamma
            s = s2
            t += 1
        out[e, 0], out[e, 1] = ret, model.goal[s]
