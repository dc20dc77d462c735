"""What policy-experts does while it learns, valued with its weights held: rounds of n steps, each played by one
policy drawn from p (enumerated) or state by state from q_s (factored), redrawn at t = 0, n, 2n, ... of an episode.

The process is not one stationary policy: within a round the agent keeps the drawn policy, so a policy with a loop
traps it until the round ends. Its exact value is a backward induction on the product state (s, i) of the state
and the policy being played; the round's phase is t mod n, known from the time, so it needs no state of its own:

    Q_t(s, i) = sum_j P(s, pi_i(s), j) (R(s, pi_i(s), j) + gamma V_{t+1}(s'_j, i))
    V_t(s, i) = Q_t(s, i)                       if t mod n != 0
    V_t(s, i) = W_t(s) = sum_i p_i Q_t(s, i)    if t mod n == 0 (a new policy is drawn)

and the value from the start is W_0(start). It costs S x N x H multiply-adds per outcome: exact while that is at
most EXACT_LIMIT (a fraction of a second in numpy) and S x N at most EXACT_STATES_POLICIES (memory), else the
process is simulated (`simulated_episodes`: 2000 episodes, fewer on long horizons so that an estimate takes about
as many steps as 2000 episodes of 200, at least 100; with a seeded generator of their own) and the value comes with
its standard error.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mwurl_cli.model.arrays import Model
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP

#: Largest S x N x H computed exactly (states x enumerated policies x horizon), and largest S x N (its arrays hold
#: a few S x N x K floats: about 300 MB at this size).
EXACT_LIMIT = 20_000_000
EXACT_STATES_POLICIES = 2_000_000
#: Episodes of a simulated estimate, and the steps it may take at most (a horizon of 10,000 gets 100 episodes).
SIMULATED, SIMULATED_STEPS = 2000, 400_000


def simulated_episodes(max_steps: int) -> int:
    """How many episodes estimate the rounds' value: SIMULATED, fewer where episodes are long, at least 100."""
    return max(100, min(SIMULATED, SIMULATED_STEPS // max(1, max_steps)))


def exact_value(mdp: TabularMDP, table: np.ndarray, p: np.ndarray, n: int, gamma: float, horizon: int):
    """(value, success probability) from the start of the round process; table (S, N): policy i's action in s."""
    s_idx = np.arange(mdp.n_states)[:, None]
    prob, reward, nxt = (x[s_idx, table] for x in (mdp.prob, mdp.reward, mdp.next_state))  # (S, N, K)
    cols = np.arange(table.shape[1])[None, :, None]
    value = np.zeros(table.shape)
    success = np.repeat(mdp.goal.astype(float)[:, None], table.shape[1], axis=1)
    for t in range(horizon - 1, -1, -1):
        value = (prob * (reward + gamma * value[nxt, cols])).sum(axis=2)
        success = (prob * success[nxt, cols]).sum(axis=2)
        success[mdp.goal] = 1.0
        if t % n == 0:  # a policy is drawn here: every policy index holds the mixture
            value = np.repeat((value @ p)[:, None], table.shape[1], axis=1)
            success = np.repeat((success @ p)[:, None], table.shape[1], axis=1)
    return mdp.from_start(value[:, 0]), mdp.from_start(success[:, 0])


class RoundLaw(NamedTuple):
    """How a round's policy is drawn: from the running sums of the weights of enumerated policies (factored False:
    policy i plays (i // A^k) % A in live state k = live_pos[s]), or state by state from softmax(eta G[s])."""

    factored: bool
    cumulative: np.ndarray  # (N,)
    live_pos: np.ndarray  # (S,) int64
    G: np.ndarray  # (S, A)
    eta: float
    n: int
    gamma: float
    max_steps: int


def simulated_value(model: Model, law: RoundLaw, seq: np.random.SeedSequence, episodes: int = SIMULATED):
    """(value, success probability, standard error of the value) of the round process, by simulation."""
    compiled = kernel_module("mwurl_cli.methods.kernels.rounds")
    from mwurl_cli.model.arrays import seed_state

    out = np.zeros((episodes, 2))
    compiled.simulate_rounds(model, law, seed_state(seq), out)
    return float(out[:, 0].mean()), float(out[:, 1].mean()), float(out[:, 0].std(ddof=1) / np.sqrt(episodes))
