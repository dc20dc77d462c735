"""§3's rules that vote: the Weighted Majority Algorithm (Algorithm 1) and Halving (§3.1), with every deterministic
policy an expert, as policy-experts' `play: majority`.

At every step, in the state s it is in, the agent plays the action whose experts (the policies that play it in s)
carry the most weight, ties at random; then every expert whose action in s is not correct there is multiplied by
beta: 1 - eta (`update: linear`, Algorithm 1), e^-eta (`update: exp`) or 1/2 (`update: halving`, §3.1). A step is
one round of the rule, and a mistake is a step whose played action is not correct.

"Correct" is mwurl's reading, since the paper leaves it undefined in RL. With `signal: q-star` an action is correct
in s when it is optimal there: its Q* (over the run's horizon) within rounding (1e-9 of its size) of the best.
With `signal: immediate` it is correct when its expected immediate reward is the highest. Both are fixed by the
model, so an optimal policy never errs (the best expert's mistakes m* are 0), and the weight of an expert factors
over states: w_i = prod_s beta^(n_s [pi_i(s) wrong in s]), n_s the updates made in s. The vote in s is then decided
by s alone: correct actions carry beta^0, wrong ones beta^(n_s) (`FactoredMajority`, any maze). `EnumeratedMajority`
keeps one log-weight per policy and sums the vote over all of them (small mazes); the two give the same plays and
weights (tested to 1e-12). Votes within 1e-9 of each other (relative) are ties: the enumerated sums of equal
weights may differ in their last bits.

The mistake bounds logged after every episode (mistakes.csv), for every expert i with m_i mistakes:

- Arora, Hazan & Kale (2012), Theorem 1.1 (weighted majority, factor 1 - eta, eta <= 1/2):
  M <= 2 (1 + eta) m_i + 2 ln N / eta.
- Littlestone & Warmuth (1994), Theorem 2.1 (factor beta in [0, 1)):
  M <= (log2 N + m_i log2(1 / beta)) / log2(2 / (1 + beta)); 2.41 (m_i + log2 N) at beta = 1/2.
- The halving algorithm, which removes every expert that errs (Littlestone 1988): M <= log2 N when some expert
  never errs. The paper's halving halves a wrong expert instead; in general its bound is then the two above
  (a counterexample to log2 N is in tests/test_majority.py), but here, where the correct actions are fixed, each
  state is voted wrong at most once (at its first visit), so M <= the states visited <= log2 N.

N = |A|^L for L non-terminal states, as for policy-experts' other forms.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from mwurl_cli.methods.base import Log, Method, Setting, episode_log, model_of
from mwurl_cli.model.arrays import seed_state
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP, optimal_values

#: One row per episode: the mistakes so far, the best expert's (m*, from the weights), and the bounds on M of the
#: rule's theorems with that m* (NaN where a theorem does not apply: AHK's needs the factor 1 - eta, eta <= 1/2).
MISTAKES = Log(
    "mistakes.csv",
    (
        ("episode", "int"),
        ("steps", "int"),
        ("mistakes", "int"),
        ("best_mistakes", "float"),
        ("bound_ahk", "float"),
        ("bound_lw", "float"),
        ("log2_n", "float"),
    ),
)
#: Votes (and Q* values) this close, relative to their size, are ties.
TIE = 1e-9


def correct_actions(mdp: TabularMDP, signal: str, setting: Setting) -> np.ndarray:
    """(S, A) bool: the actions correct in each state (see the module); every action in a terminal state."""
    score = mdp.expected_reward() if signal == "immediate" else optimal_values(mdp, setting.gamma, setting.max_steps)[1]
    top = score.max(axis=1, keepdims=True)
    right = score >= top - TIE * np.maximum(1.0, np.abs(top))
    right[mdp.terminal] = True
    return right


def log_beta(update: str, eta: float) -> float:
    """log of the factor a wrong expert is multiplied by."""
    return {"linear": math.log1p(-eta), "exp": -eta, "halving": math.log(0.5)}[update]


def bounds(m_best: float, log_n: float, update: str, eta: float) -> tuple[float, float, float]:
    """(AHK, LW, log2 N) bounds on the mistakes given the best expert's m_best and ln N (see the module)."""
    beta = math.exp(log_beta(update, eta))
    factor = 0.5 if update == "halving" else eta
    ahk = 2 * (1 + factor) * m_best + 2 * log_n / factor if update != "exp" and factor <= 0.5 else math.nan
    log2_n = log_n / math.log(2)
    lw = (log2_n + m_best * math.log2(1 / beta)) / math.log2(2 / (1 + beta))
    return ahk, lw, log2_n


class MajorityHyper(NamedTuple):
    """The kernels' numbers: log beta (a wrong expert's factor), the episode length, the discount."""

    log_beta: float
    max_steps: int
    gamma: float


class Majority(Method):
    """What both forms share: the correct actions, the mistakes, the log, the deployed vote."""

    form = ""

    def __init__(self, mdp: TabularMDP, params: Any, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.right = correct_actions(mdp, params.signal, setting)
        self.live = np.flatnonzero(~mdp.terminal)
        self.log_n = len(self.live) * math.log(mdp.n_actions)
        self.rng = seed_state(seq)
        self.h = MajorityHyper(log_beta(params.update, params.eta), setting.max_steps, setting.gamma)
        self.mistakes = 0
        self.trace = np.zeros((0, 3), dtype=np.int64)
        self._rows: list[tuple] = []

    def policy(self) -> np.ndarray:
        """The vote in every state, ties split evenly (the exact mean of the random tie-breaking): what the
        agent plays, so its behaviour too."""
        votes = self.votes()
        near = votes >= votes.max(axis=1, keepdims=True) * (1 - TIE)
        return near / near.sum(axis=1, keepdims=True)

    def votes(self) -> np.ndarray:
        raise NotImplementedError

    def best_mistakes(self) -> float:
        raise NotImplementedError

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        out, log = episode_log(count, self.trace)
        counts = np.zeros(count, dtype=np.int64)
        stats = np.array([self.mistakes], dtype=np.int64)
        self._play(model_of(self.mdp), log, counts, stats)
        self.mistakes = int(stats[0])
        best = self.best_mistakes()
        for e in range(count):
            ahk, lw, log2_n = bounds(best, self.log_n, self.params.update, self.params.eta)
            self._rows.append((first + e, int(out["steps"][e]), int(counts[e]), best, ahk, lw, log2_n))
        return out

    def _play(self, model: Any, log: Any, counts: np.ndarray, stats: np.ndarray) -> None:
        raise NotImplementedError

    def drain_logs(self) -> dict[str, list[tuple]]:
        rows, self._rows = self._rows, []
        return {MISTAKES.file: rows}


class FactoredMajority(Majority):
    """The weights as one count per state, n (S,) int64: the updates made there (each wrong action's log-weight is
    n_s log beta, a correct one's 0); any maze."""

    form = "factored"

    def __init__(self, mdp: TabularMDP, params: Any, setting: Setting, seq: np.random.SeedSequence):
        super().__init__(mdp, params, setting, seq)
        self.n = np.zeros(mdp.n_states, dtype=np.int64)

    def log_weights(self) -> np.ndarray:
        """(S, A): the log-weight of each action's experts in each state, up to the same constant."""
        return np.where(self.right, 0.0, self.n[:, None] * self.h.log_beta)

    def votes(self) -> np.ndarray:
        return np.exp(self.log_weights())

    def best_mistakes(self) -> float:
        return 0.0  # an expert correct in every state exists (every state has a correct action): m* = 0

    def _play(self, model: Any, log: Any, counts: np.ndarray, stats: np.ndarray) -> None:
        compiled = kernel_module("mwurl_cli.methods.kernels.majority")

        compiled.play_factored(model, self.right, self.n, self.h, self.rng, log, counts, stats)


class EnumeratedMajority(Majority):
    """One log-weight per policy, logw (N,): the vote summed over every policy at every step (small mazes)."""

    form = "enumerate"

    def __init__(self, mdp: TabularMDP, params: Any, setting: Setting, seq: np.random.SeedSequence):
        super().__init__(mdp, params, setting, seq)
        self.logw = np.zeros(mdp.n_actions ** len(self.live))
        self.position = np.full(mdp.n_states, -1, dtype=np.int64)
        self.position[self.live] = np.arange(len(self.live))

    def votes(self) -> np.ndarray:
        w = np.exp(self.logw - self.logw.max())
        out = np.ones((self.mdp.n_states, self.mdp.n_actions))
        tensor = w.reshape((self.mdp.n_actions,) * len(self.live))
        n_live = len(self.live)
        for k, s in enumerate(self.live):
            out[s] = tensor.sum(axis=tuple(j for j in range(n_live) if j != n_live - 1 - k))
        return out

    def best_mistakes(self) -> float:
        return float(self.logw.max() / self.h.log_beta) + 0.0  # the least-penalized policy's mistakes

    def _play(self, model: Any, log: Any, counts: np.ndarray, stats: np.ndarray) -> None:
        compiled = kernel_module("mwurl_cli.methods.kernels.majority")

        compiled.play_enumerated(model, self.right, self.logw, (self.h, self.position), self.rng, log, counts, stats)


def draw_mistakes(table: dict[str, np.ndarray], ax: Any, colour: str, params: dict[str, Any]) -> None:
    """The mistakes so far against the episodes, one line per seed, and the rule's bounds (dashed)."""
    for i, seed in enumerate(np.unique(table["seed"])):
        sel = table["seed"] == seed
        ax.plot(
            table["episode"][sel] + 1,
            table["mistakes"][sel],
            color=colour,
            lw=0.9,
            alpha=0.8,
            label="mistakes M" if i == 0 else None,
            drawstyle="steps-post",
        )
    first = table["seed"] == table["seed"][0]
    x = table["episode"][first] + 1
    names = {
        "bound_ahk": "AHK Thm 1.1: 2(1+eta)m* + 2 ln N/eta",
        "bound_lw": "LW Thm 2.1: (log2 N + m* log2(1/beta))/log2(2/(1+beta))",
    }
    if params.get("update") == "halving":
        names["log2_n"] = "halving: log2 N"
    for (column, label), style in zip(names.items(), ((0, (4, 2)), (0, (1, 1)), (0, (6, 2, 1, 2))), strict=False):
        if np.isfinite(table[column][first]).any():
            ax.plot(x, table[column][first], color="0.35", lw=0.9, ls=style, label=label)
    ax.set(xlabel="episode", ylabel="mistakes so far")
    ax.grid(True)
    ax.legend(loc="center right", fontsize=6)
