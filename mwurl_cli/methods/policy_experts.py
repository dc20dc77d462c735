"""§4.1 every deterministic policy as an expert: rounds of n steps with one sampled policy, MWU over all policies.

Two exact forms, a class each. `EnumeratedExperts` keeps one log-weight per policy (N = |A|^L for L non-terminal
states); its rounds run in a loop here, each round's steps in a kernel. `FactoredExperts` (exponential update only)
keeps G (S, A): since the loss is additive over states, exp(-eta sum_t l_t(i)) factorizes into one softmax per state,
q_s(a) ~ exp(eta G(s, a)), G(s, a) = sum_t 2 (N_t(s) / n_t) x_t(s, a); its episodes, rounds and updates run whole in
one kernel, the signal q-pi (the exact Q of the current marginal policy) recomputed there at every round. On small
mazes the two agree (tested to 1e-12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.methods.base import FigureSpec, Log, Method, MethodSpec, Setting, episode_buffers, episode_log, model_of
from mwurl_cli.methods.majority import MISTAKES, EnumeratedMajority, FactoredMajority, draw_mistakes
from mwurl_cli.methods.mwu import EXP, RULES, eta_warnings, regret_bound, softmax_rows
from mwurl_cli.methods.rounds import (
    EXACT_LIMIT,
    EXACT_STATES_POLICIES,
    RoundLaw,
    exact_value,
    simulated_episodes,
    simulated_value,
)
from mwurl_cli.model.arrays import seed_state
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP, evaluate_policy, optimal_values
from mwurl_cli.params import Check, param

#: One row per round: its losses (the sampled policy's, and the expectation under p_t), the cumulative regret
#: against the best policy in hindsight and the theorem's bound on it.
EXPERTS = Log(
    "experts.csv",
    (
        ("round", "int"),
        ("episode", "int"),
        ("steps", "int"),
        ("sampled_loss", "float"),
        ("expected_loss", "float"),
        ("regret", "float"),
        ("bound", "float"),
    ),
)


@dataclass(frozen=True)
class PolicyExpertsParams:
    """Hyperparameters of policy experts."""

    eta: float | None = param(
        None,
        "MWU learning rate in (0, 1), 0.1 where not given; the linear rule's theorem assumes eta <= 1/2; halving's "
        "is fixed at 1/2 (a wrong expert's weight is halved)",
        Check(0.0, 1.0, lo_open=True, hi_open=True),
    )
    play: str = param(
        "sample",
        "how a round picks what it plays: sample (Algorithm 2, the meta-algorithm: one policy drawn with "
        "probability w_i / W for n steps) or majority (Algorithm 1, weighted majority: at every step the action "
        "whose experts carry the most weight, ties at random; wrong experts multiplied by 1 - eta, see update)",
        Check(choices=("sample", "majority")),
    )
    n: int = param(
        10, "steps per round with one sampled policy (cut short at the end of an episode)", Check(1, 10_000_000)
    )
    update: str = param(
        "linear",
        "linear: w(1 - eta l) (Algorithm 2, the paper's); exp: w exp(-eta l) (Hedge); halving (play: majority "
        "only): a wrong expert's weight halved (§3.1)",
        Check(choices=(*RULES, "halving")),
    )
    form: str = param(
        "auto",
        "enumerate every policy, or the factored exact form (exp only); auto: enumerate up to max_experts",
        Check(choices=("auto", "enumerate", "factored")),
    )
    max_experts: int = param(4**10, "largest number of policies to enumerate (at most 4^12)", Check(1, 4**12))
    signal: str = param(
        "immediate",
        "score x(s, a): immediate expected reward (the paper's), q-star (Q*), or q-pi (Q of the current policy); "
        "with play: majority, what makes an action correct: the highest expected immediate reward, or optimal by Q*",
        Check(choices=("immediate", "q-star", "q-pi")),
    )
    scaling: str = param(
        "max-min",
        "max-min over each state's actions (the paper's), or none: one fixed affine map of the whole signal to [0, 1]",
        Check(choices=("max-min", "none")),
    )
    deploy: str = param(
        "marginal",
        "the policy evaluated as the method's (value, success, gap): marginal, q_s(a) = P_p(pi_i(s) = a), defined "
        "from the first episode (uniform) and the default, so earlier runs keep their numbers; or leader, the "
        "policy of highest weight (one the rounds can play). What the rounds do is behaviour_value either way",
        Check(choices=("marginal", "leader")),
    )

    def __post_init__(self) -> None:
        """The rule's step size where none is given (0.1; halving's is 1/2), and what the rules cannot take."""
        if self.update == "halving" and self.eta not in (None, 0.5):
            raise ValueError(
                f"update: halving halves a wrong expert's weight (its eta is 1/2); eta {self.eta:g} "
                "cannot be set with it: leave eta out"
            )
        object.__setattr__(self, "eta", 0.5 if self.update == "halving" else 0.1 if self.eta is None else self.eta)
        if self.update == "halving" and self.play != "majority":
            raise ValueError("update: halving is §3.1's rule for play: majority (a right or wrong vote); set it")
        if self.play == "majority" and self.signal == "q-pi":
            raise ValueError("play: majority needs a fixed correct action: signal immediate or q-star, not q-pi")
        if self.play == "majority" and self.eta < 1e-6:
            raise ValueError(f"play: majority compares votes within 1e-9: eta {self.eta:g} is below its 1e-6")


def choose_form(mdp: TabularMDP, params: PolicyExpertsParams, source: str = "") -> str:
    """The form to run; a linear update over more policies than max_experts is refused with what to do instead."""
    live = int((~mdp.terminal).sum())
    big = live * math.log(mdp.n_actions) > math.log(params.max_experts) + 1e-9
    if params.play == "majority":  # its weights factor over states with any update: the factored form is exact
        return "factored" if params.form == "factored" or (params.form == "auto" and big) else "enumerate"
    if params.form == "factored" and params.update != "exp":
        raise MwurlError(
            f"{source}methods.policy-experts: form: factored needs update: exp (the linear update does not factorize)"
        )
    if params.form == "factored" or (params.form == "auto" and big and params.update == "exp"):
        return "factored"
    if big:
        raise MwurlError(
            f"{source}{mdp.name} has {live} non-terminal states, so policy-experts would enumerate "
            f"{mdp.n_actions}^{live} = {_power(mdp.n_actions, live)} policies, above max_experts = "
            f"{params.max_experts}; "
            "use update: exp (the factored form is exact on any maze), a smaller maze, or a larger max_experts"
        )
    return "enumerate"


def _power(base: int, exponent: int) -> str:
    """base^exponent in scientific notation, without overflowing a float."""
    digits = exponent * math.log10(base)
    return f"{10 ** (digits % 1):.3g}e+{int(digits):02d}"


class PolicyExperts(Method):
    """MWU over deterministic policies: what both forms share (the signal, its scores, the log of rounds)."""

    form = ""

    def __init__(self, mdp: TabularMDP, params: PolicyExpertsParams, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.rule = RULES[params.update]
        self.live = np.flatnonzero(~mdp.terminal)
        self.log_n_experts = len(self.live) * math.log(mdp.n_actions)  # ln N, N = |A|^L
        self.rng = seed_state(seq)
        self.G = np.zeros(
            (mdp.n_states, mdp.n_actions)
        )  # cumulative 2 (N_t(s)/n_t) x_t(s, a): L(i) = T - sum_s G(s, pi_i(s))
        self.rounds = 0
        self.alg_loss = 0.0  # sum_t p_t . l_t
        self.abs_sum = 0.0  # the bound's sum: |l_t(leader)| (linear) or p_t . l_t^2 (exp)
        self._simulation = (seq.entropy, seq.spawn_key)  # a generator of its own for estimates of the rounds
        self.fixed_x = None if params.signal == "q-pi" else self._scores(self._signal(None))
        self._rows: list = []

    # -- the signal x_t(s, a) in [0, 1] -------------------------------------------------------------------------------
    def _signal(self, policy: np.ndarray | None) -> np.ndarray:
        m, setting = self.mdp, self.setting
        if self.params.signal == "immediate":
            return m.expected_reward()
        if self.params.signal == "q-star":
            return optimal_values(m, setting.gamma, setting.max_steps)[1]
        v = evaluate_policy(m, policy, setting.gamma, setting.max_steps - 1, success=False).values
        return np.einsum("saj,saj->sa", m.prob, m.reward + setting.gamma * v[m.next_state])

    def _bound(self) -> float:
        """The affine map of scaling none: |y| <= max|r| times the effective horizon of the signal."""
        g, h = self.setting.gamma, self.setting.max_steps
        steps = 1.0 if self.params.signal == "immediate" else min(h, 1.0 / (1.0 - g) if g < 1 else h)
        return max(float(np.abs(self.mdp.reward).max()), 1e-12) * steps

    def _scores(self, y: np.ndarray) -> np.ndarray:
        if self.params.scaling == "none":
            bound = self._bound()  # one affine map for every state
            return np.clip((y + bound) / (2 * bound), 0.0, 1.0)
        lo, hi = y.min(axis=1, keepdims=True), y.max(axis=1, keepdims=True)
        span = hi - lo
        # A state where every action scores the same is uninformative: the neutral 1/2 (loss 0).
        return np.where(span > 0, (y - lo) / np.where(span > 0, span, 1.0), 0.5)

    # -- the runner's interface ----------------------------------------------------------------------------------------
    def policy(self) -> np.ndarray:
        """The deployed policy: the marginal of the current distribution, or its leader (`deploy`)."""
        return self.leader_policy() if self.params.deploy == "leader" else self.marginal()

    def leader_policy(self) -> np.ndarray:
        """The deterministic policy of highest weight (ties: the first)."""
        m = self.mdp
        pol = np.full((m.n_states, m.n_actions), 1.0 / m.n_actions)
        pol[self.live] = np.eye(m.n_actions)[self._leader_actions()[self.live]]
        return pol

    def _leader_actions(self) -> np.ndarray:
        raise NotImplementedError

    def marginal(self) -> np.ndarray:
        """The marginal policy of the current distribution over policies: q_s(a) = P_{i ~ p}(pi_i(s) = a)."""
        raise NotImplementedError

    def _simulated(self, law: RoundLaw) -> tuple[float, float, float | None]:
        """The rounds' value with the weights held, by simulation (a generator of its own, seeded by the task)."""
        entropy, key = self._simulation
        seq = np.random.SeedSequence(entropy, spawn_key=(*key, 1, law.episode))
        return simulated_value(model_of(self.mdp), law.law, seq, simulated_episodes(law.law.max_steps))

    def _live_positions(self) -> np.ndarray:
        live_pos = np.full(self.mdp.n_states, -1, dtype=np.int64)
        live_pos[self.live] = np.arange(len(self.live))
        return live_pos

    def drain_logs(self) -> dict[str, list[tuple]]:
        chunks, self._rows = self._rows, []
        rows: list[tuple] = []
        for chunk in chunks:
            if isinstance(chunk, tuple):
                rows.append(chunk)
            else:  # a block of the compiled kernel: round, episode and steps are whole numbers
                rows += [(int(r[0]), int(r[1]), int(r[2]), *map(float, r[3:])) for r in chunk.tolist()]
        return {EXPERTS.file: rows}


class _Law(NamedTuple):
    law: RoundLaw
    episode: int


class EnumeratedExperts(PolicyExperts):
    """Every policy's log-weight: the rounds in a loop here (each round's steps in `play_round`), the update on the
    weights as whole-array numpy; any update rule, any signal."""

    form = "enumerate"

    def __init__(self, mdp: TabularMDP, params: PolicyExpertsParams, setting: Setting, seq: np.random.SeedSequence):
        super().__init__(mdp, params, setting, seq)
        # Policy i plays action (i // A^k) % A in live state k: the log-weights as a tensor of shape (A,) * L have
        # live state k on axis L - 1 - k, so each round's work is whole-array numpy on views.
        self.logw = np.zeros(mdp.n_actions ** len(self.live))
        # p_t(i) = w(i) / W with w = exp(logw - max logw); the running sums of w, kept in step, serve the draws.
        self.w = np.ones(len(self.logw))
        self.cumulative = np.cumsum(self.w)
        self.leader = np.zeros(mdp.n_states, dtype=np.int64)
        self.history = _History(mdp.n_actions)

    def _leader_actions(self) -> np.ndarray:
        return self._actions_of(int(np.argmax(self.logw)))

    def _actions_of(self, expert: int) -> np.ndarray:
        """Policy `expert`'s action in every state (S,), 0 in terminal ones."""
        actions = np.zeros(self.mdp.n_states, dtype=np.int64)
        actions[self.live] = (expert // self.mdp.n_actions ** np.arange(len(self.live))) % self.mdp.n_actions
        return actions

    def marginal(self) -> np.ndarray:
        m = self.mdp
        pol = np.full((m.n_states, m.n_actions), 1.0 / m.n_actions)
        tensor, n_live = self._tensor(self.w / self.cumulative[-1]), len(self.live)
        for k, s in enumerate(self.live):
            pol[s] = tensor.sum(axis=tuple(j for j in range(n_live) if j != n_live - 1 - k))
        return pol

    def _tensor(self, flat: np.ndarray) -> np.ndarray:
        """A flat (N,) array over policies as a view of shape (A,) * L; live state k is axis L - 1 - k."""
        return flat.reshape((self.mdp.n_actions,) * len(self.live))

    def behaviour_estimate(self, gamma: float, max_steps: int, episode: int) -> tuple[float, float, float | None]:
        """The rounds' value with the weights held: exact within EXACT_LIMIT, else simulated."""
        m, n = self.mdp, self.params.n
        size = m.n_states * len(self.logw)
        if size * max_steps <= EXACT_LIMIT and size <= EXACT_STATES_POLICIES:
            a, policies = m.n_actions, np.arange(len(self.logw))
            table = np.zeros((m.n_states, len(self.logw)), dtype=np.int64)  # policy i's action in s, i on axis 1
            table[self.live] = (policies[None, :] // a ** np.arange(len(self.live))[:, None]) % a
            return (*exact_value(m, table, self.w / self.cumulative[-1], n, gamma, max_steps), None)
        law = RoundLaw(False, self.cumulative, self._live_positions(), self.G, self.params.eta, n, gamma, max_steps)
        return self._simulated(_Law(law, episode))

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        compiled = kernel_module("mwurl_cli.methods.kernels.policy_experts")
        from mwurl_cli.model.kernels import first_state, uniform

        m, setting, model = self.mdp, self.setting, model_of(self.mdp)
        out = episode_buffers(count)
        actions = np.zeros(m.n_states, dtype=np.int64)
        visits = np.zeros(m.n_states, dtype=np.int64)
        acc = np.zeros(3)  # return, discounted return, discount scale: carried across the rounds of an episode
        for e in range(count):
            state, t = first_state(model, self.rng), 0
            acc[:] = (0.0, 0.0, 1.0)
            while True:
                x = self.fixed_x if self.fixed_x is not None else self._scores(self._signal(self.marginal()))
                before = self.w
                c = self.cumulative
                expert = min(int(np.searchsorted(c, uniform(self.rng) * c[-1], side="right")), len(c) - 1)
                actions[self.live] = (expert // m.n_actions ** np.arange(len(self.live))) % m.n_actions
                visits[:] = 0
                n = min(self.params.n, setting.max_steps - t)
                state, steps, done = compiled.play_round(
                    model, state, actions, self.G, self.params.eta, n, setting.gamma, self.rng, visits, acc
                )
                t += steps
                self._update(x, visits, steps, actions, before, first + e)
                if done or t >= setting.max_steps:
                    break
            out["return"][e], out["discounted_return"][e], out["steps"][e] = acc[0], acc[1], t
            out["goal"][e] = m.goal[state]
            out["train_return"][e] = acc[0]
        return out

    def _update(
        self, x: np.ndarray, visits: np.ndarray, steps: int, actions: np.ndarray, before: np.ndarray, episode: int
    ) -> None:
        """One round's MWU update of every policy, and its row of experts.csv."""
        eta = self.params.eta
        states = np.flatnonzero(visits)
        weight = visits[states] / steps  # N_t(s) / n_t
        xs = x[states]  # (k, A)
        sampled = 1.0 - 2.0 * float(weight @ xs[np.arange(len(states)), actions[states]])
        expected, second = self._reweigh(states, weight, xs, before)
        self.G[states] += 2.0 * weight[:, None] * xs
        self.rounds += 1
        self.alg_loss += expected
        self.history.append(states, weight, xs)
        best = self.rounds - float(self.G.max(axis=1)[self.live].sum())  # min_i L_T(i) = T - sum_s max_a G(s, a)
        if self.rule == EXP:
            self.abs_sum += second  # AHK Theorem 2.3: eta sum_t p_t . m_t^2 + ln N / eta
        else:
            leader = self.G.argmax(axis=1)  # AHK Theorem 2.1 for the leader: eta sum_t |m_t(i*)| + ln N / eta
            if np.array_equal(leader, self.leader):
                self.abs_sum += abs(1.0 - 2.0 * float(weight @ xs[np.arange(len(states)), leader[states]]))
            else:
                self.leader = leader
                self.abs_sum = self.history.abs_loss_sum(leader)
        bound = regret_bound(self.abs_sum, eta, self.log_n_experts)
        self._rows.append((self.rounds, episode, steps, sampled, expected, self.alg_loss - best, bound))

    def _reweigh(self, states: np.ndarray, weight: np.ndarray, xs: np.ndarray, before: np.ndarray) -> tuple:
        """The weights after the round, and (E_p[l], E_p[l^2]) under the weights before it. l_t(i) = 1 - 2 sum_k
        w_k x_k(pi_i(s_k)) depends only on the actions in the visited states: computed (and its factor) on their
        axes alone, the factor then broadcast over every policy."""
        n_live, axes = len(self.live), [len(self.live) - 1 - int(k) for k in np.searchsorted(self.live, states)]
        contrib = np.zeros([self.mdp.n_actions if j in axes else 1 for j in range(n_live)])
        for w, axis, row in zip(weight, axes, xs, strict=True):
            shape = [1] * n_live
            shape[axis] = self.mdp.n_actions
            contrib = contrib + w * row.reshape(shape)
        loss = 1.0 - 2.0 * contrib  # eq. of §4.1, for every combination of visited actions
        others = tuple(j for j in range(n_live) if j not in axes)
        p_visited = self._tensor(before).sum(axis=others, keepdims=True) / self.cumulative[-1]
        expected = float((p_visited * loss).sum())
        second = float((p_visited * loss**2).sum())
        mwu = kernel_module("mwurl_cli.methods.kernels.mwu")

        factor = np.zeros(loss.size)
        mwu.update(factor, loss.ravel(), self.params.eta, self.rule)
        tensor = self._tensor(self.logw)
        tensor += factor.reshape(loss.shape)
        np.subtract(self.logw, self.logw.max(), out=self.w)
        np.exp(self.w, out=self.w)
        np.cumsum(self.w, out=self.cumulative)
        return expected, second


class FactoredExperts(PolicyExperts):
    """One softmax per state over G: whole episodes, their rounds and updates in one kernel (`run_factored`), the
    q-pi signal recomputed in it at every round; the exponential rule only."""

    form = "factored"

    def __init__(self, mdp: TabularMDP, params: PolicyExpertsParams, setting: Setting, seq: np.random.SeedSequence):
        super().__init__(mdp, params, setting, seq)
        self.sum_max = 0.0  # sum over states of max_a G(s, a), kept by the kernel

    def _leader_actions(self) -> np.ndarray:
        return self.G.argmax(axis=1)

    def marginal(self) -> np.ndarray:
        return softmax_rows(self.params.eta * self.G)

    def behaviour_estimate(self, gamma: float, max_steps: int, episode: int) -> tuple[float, float, float | None]:
        """The rounds' value with the weights held, simulated (there are too many policies to value exactly)."""
        n = self.params.n
        law = RoundLaw(True, np.ones(1), self._live_positions(), self.G, self.params.eta, n, gamma, max_steps)
        return self._simulated(_Law(law, episode))

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        compiled = kernel_module("mwurl_cli.methods.kernels.policy_experts")

        m, setting = self.mdp, self.setting
        capacity = count * -(-setting.max_steps // self.params.n)
        log = np.zeros((capacity, len(EXPERTS.columns)))
        stats = np.array([self.rounds, self.alg_loss, self.abs_sum, self.sum_max])
        q_pi = self.fixed_x is None
        h = FactoredHyper(
            self.params.eta,
            self.params.n,
            setting.gamma,
            setting.max_steps,
            self.log_n_experts,
            q_pi,
            self.params.scaling == "max-min",
            self._bound(),
        )
        x = np.zeros((m.n_states, m.n_actions)) if q_pi else self.fixed_x
        out, episodes = episode_log(count, np.zeros((0, 3), dtype=np.int64))
        rows = compiled.run_factored(model_of(m), self.G, x, h, first, self.rng, stats, episodes, log)
        self.rounds, self.alg_loss, self.abs_sum, self.sum_max = int(stats[0]), *map(float, stats[1:])
        self._rows.append(log[:rows])
        return out


def build(mdp: TabularMDP, params: PolicyExpertsParams, setting: Setting, seq: np.random.SeedSequence) -> PolicyExperts:
    """The form the parameters and the maze call for (see `choose_form`)."""
    factored = choose_form(mdp, params) == "factored"
    if params.play == "majority":
        return (FactoredMajority if factored else EnumeratedMajority)(mdp, params, setting, seq)
    return (FactoredExperts if factored else EnumeratedExperts)(mdp, params, setting, seq)


class _History:
    """Every round's visited states, weights N_t(s)/n_t and scores x_t(s, .): to re-score past rounds for a leader."""

    def __init__(self, n_actions: int):
        self.size, self.rounds = 0, 0
        self.round = np.zeros(64, dtype=np.int64)
        self.state = np.zeros(64, dtype=np.int64)
        self.weight = np.zeros(64)
        self.x = np.zeros((64, n_actions))

    def append(self, states: np.ndarray, weight: np.ndarray, xs: np.ndarray) -> None:
        k = len(states)
        while self.size + k > len(self.round):
            self.round, self.state, self.weight, self.x = (
                np.concatenate([a, np.zeros_like(a)]) for a in (self.round, self.state, self.weight, self.x)
            )
        sl = slice(self.size, self.size + k)
        self.round[sl], self.state[sl], self.weight[sl], self.x[sl] = self.rounds, states, weight, xs
        self.size += k
        self.rounds += 1

    def abs_loss_sum(self, leader: np.ndarray) -> float:
        """sum_t |l_t(pi)| for the deterministic policy pi = leader (S,)."""
        n = self.size
        score = self.weight[:n] * self.x[np.arange(n), leader[self.state[:n]]]
        per_round = np.bincount(self.round[:n], weights=score, minlength=self.rounds)
        return float(np.abs(1.0 - 2.0 * per_round).sum())


class FactoredHyper(NamedTuple):
    """The factored kernel's numbers (log_n: ln N of the bound, N = |A|^L); with q_pi, the signal is the exact Q of
    the current marginal policy, recomputed at every round and scaled per state (max_min) or by one affine map of
    `bound`."""

    eta: float
    n: int
    gamma: float
    max_steps: int
    log_n: float
    q_pi: bool = False
    max_min: bool = True
    bound: float = 1.0


def draw_regret(experts: dict[str, np.ndarray], ax: Any, colour: str, params: dict[str, Any]) -> None:
    """The cumulative regret against the best policy in hindsight and the bound of the rule's theorem (AHK Theorem
    2.1 for the linear rule, 2.3 for the exponential one), one line per seed."""
    exp = params.get("update", "linear") == "exp"
    bound = "AHK Thm 2.3: eta sum p.m^2 + ln N / eta" if exp else "AHK Thm 2.1: eta sum |m(i*)| + ln N / eta"
    for i, seed in enumerate(np.unique(experts["seed"])):
        sel = experts["seed"] == seed
        rounds = experts["round"][sel]
        ax.plot(rounds, experts["regret"][sel], color=colour, lw=0.9, alpha=0.8, label="regret" if i == 0 else None)
        label = f"bound ({bound})" if i == 0 else None
        ax.plot(rounds, experts["bound"][sel], color="0.35", lw=0.9, ls=(0, (4, 2)), alpha=0.8, label=label)
    ax.set(xlabel="round", ylabel="cumulative loss difference")
    ax.grid(True)
    ax.legend(loc="upper left", fontsize=6)


#: The factored form with the q-pi signal evaluates the current policy exactly inside its kernel, at every round:
#: an episode of it does states x outcomes x max_steps x rounds multiply-adds in one compiled call, which no signal
#: can interrupt. Above this many (about 0.3 s on this project's machine) the run is refused.
Q_PI_EPISODE_WORK = 1 << 27


def check(mdp: TabularMDP, params: PolicyExpertsParams, setting: Setting, source: str) -> None:
    """Refuse, before running, a maze with too many policies to enumerate under the linear update, and a q-pi
    signal in the factored form whose episode would be one compiled call too long to stop (Q_PI_EPISODE_WORK)."""
    if choose_form(mdp, params, source) != "factored" or params.signal != "q-pi":
        return
    rounds = -(-setting.max_steps // params.n)
    work = mdp.prob.size * setting.max_steps * rounds
    if work > Q_PI_EPISODE_WORK:
        raise MwurlError(
            f"{source}methods.policy-experts: signal q-pi evaluates the policy exactly at each of an episode's "
            f"{rounds} rounds, {work:.3g} multiply-adds an episode in one compiled call (at most "
            f"{Q_PI_EPISODE_WORK:.3g}, so that Ctrl-C is seen within about half a second): use a larger n, a smaller "
            "max_steps or maze, or signal q-star"
        )


SPEC = MethodSpec(
    name="policy-experts",
    params=PolicyExpertsParams,
    build=build,
    summary="every deterministic policy an MWU expert, rounds of n steps, max-min scaled losses (paper §4.1)",
    colour="#882255",  # wine (Paul Tol's muted scheme)
    check=check,
    logs=(EXPERTS, MISTAKES),
    figures=(
        FigureSpec("regret", EXPERTS.file, "regret vs the theorem's bound", draw_regret),
        FigureSpec("mistakes", MISTAKES.file, "mistakes vs the rules' bounds", draw_mistakes),
    ),
    warnings=eta_warnings,
)
