"""§4.1 every deterministic policy as an expert: rounds of n steps with one sampled policy, MWU over all policies.

Two exact forms. `enumerate` keeps one log-weight per policy (N = |A|^L for L non-terminal states). `factored`
(exponential update only) keeps G (S, A): since the loss is additive over states, exp(-eta sum_t l_t(i)) factorizes
into one softmax per state, q_s(a) ~ exp(eta G(s, a)), G(s, a) = sum_t 2 (N_t(s) / n_t) x_t(s, a).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.methods.base import FigureSpec, Log, Method, MethodSpec, Setting, episode_buffers, episode_log, model_of
from mwurl_cli.methods.mwu import EXP, RULES, eta_warnings, regret_bound, softmax_rows, update
from mwurl_cli.methods.rounds import (
    EXACT_LIMIT,
    EXACT_STATES_POLICIES,
    RoundLaw,
    exact_value,
    simulated_episodes,
    simulated_value,
)
from mwurl_cli.model.jit import njit
from mwurl_cli.model.kernels import (
    NEW_EPISODE,
    end_episode,
    first_state,
    max_row,
    sample_row,
    seed_state,
    softmax_row,
    step,
    tally,
    uniform,
)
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

    eta: float = param(
        0.1,
        "MWU learning rate in (0, 1); the linear rule's theorem assumes eta <= 1/2",
        Check("float", 0.0, 1.0, lo_open=True, hi_open=True),
    )
    n: int = param(
        10, "steps per round with one sampled policy (cut short at the end of an episode)", Check("int", 1, 10_000_000)
    )
    update: str = param(
        "linear",
        "linear: w(1 - eta l) (Algorithm 2, the paper's); exp: w exp(-eta l) (Hedge)",
        Check("str", choices=tuple(RULES)),
    )
    form: str = param(
        "auto",
        "enumerate every policy, or the factored exact form (exp only); auto: enumerate up to max_experts",
        Check("str", choices=("auto", "enumerate", "factored")),
    )
    max_experts: int = param(4**10, "largest number of policies to enumerate (at most 4^12)", Check("int", 1, 4**12))
    signal: str = param(
        "immediate",
        "score x(s, a): immediate expected reward (the paper's), q-star (Q*), or q-pi (Q of the current policy)",
        Check("str", choices=("immediate", "q-star", "q-pi")),
    )
    scaling: str = param(
        "max-min",
        "max-min over each state's actions (the paper's), or none: one fixed affine map of the whole signal to [0, 1]",
        Check("str", choices=("max-min", "none")),
    )
    deploy: str = param(
        "marginal",
        "the policy evaluated as the method's (value, success, gap): marginal, q_s(a) = P_p(pi_i(s) = a), defined "
        "from the first episode (uniform) and the default, so earlier runs keep their numbers; or leader, the "
        "policy of highest weight (one the rounds can play). What the rounds do is behaviour_value either way",
        Check("str", choices=("marginal", "leader")),
    )


def choose_form(mdp: TabularMDP, params: PolicyExpertsParams, source: str = "") -> str:
    """The form to run; a linear update over more policies than max_experts is refused with what to do instead."""
    live = int((~mdp.terminal).sum())
    big = live * math.log(mdp.n_actions) > math.log(params.max_experts) + 1e-9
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
    """MWU over deterministic policies; the per-step loop of a round is compiled, the round's update is numpy."""

    def __init__(self, mdp: TabularMDP, params: PolicyExpertsParams, setting: Setting, seq: np.random.SeedSequence):
        self.mdp, self.params, self.setting = mdp, params, setting
        self.form = choose_form(mdp, params)
        self.rule = RULES[params.update]
        self.live = np.flatnonzero(~mdp.terminal)
        self.log_n_experts = len(self.live) * math.log(mdp.n_actions)  # ln N, N = |A|^L
        self.rng = seed_state(seq)
        self.G = np.zeros(
            (mdp.n_states, mdp.n_actions)
        )  # cumulative 2 (N_t(s)/n_t) x_t(s, a): L(i) = T - sum_s G(s, pi_i(s))
        if self.form == "enumerate":
            # Policy i plays action (i // A^k) % A in live state k: the log-weights as a tensor of shape (A,) * L
            # have live state k on axis L - 1 - k, so each round's work is whole-array numpy on views.
            self.logw = np.zeros(mdp.n_actions ** len(self.live))
            # p_t(i) = w(i) / W with w = exp(logw - max logw); the running sums of w, kept in step, serve the draws.
            self.w = np.ones(len(self.logw))
            self.cumulative = np.cumsum(self.w)
        self.rounds = 0
        self.sum_max = 0.0  # sum over states of max_a G(s, a), kept by the compiled factored kernel
        self.alg_loss = 0.0  # sum_t p_t . l_t
        self.abs_sum = 0.0  # the bound's sum: |l_t(leader)| (linear) or p_t . l_t^2 (exp)
        self.leader = np.zeros(mdp.n_states, dtype=np.int64)
        self.history = _History(mdp.n_actions)
        self._simulation = (seq.entropy, seq.spawn_key)  # a generator of its own for estimates of the rounds
        self.fixed_x = None if params.signal == "q-pi" else self._scores(self._signal(None))
        self._rows: list = []
        #: Run the factored form with a fixed signal in one compiled kernel (False: the general round loop below).
        self.compiled = True

    # -- the signal x_t(s, a) in [0, 1] -------------------------------------------------------------------------------
    def _signal(self, policy: np.ndarray | None) -> np.ndarray:
        m, s = self.mdp, self.setting
        if self.params.signal == "immediate":
            return m.expected_reward()
        if self.params.signal == "q-star":
            return optimal_values(m, s.gamma, s.max_steps)[1]
        v = evaluate_policy(m, policy, s.gamma, s.max_steps - 1).values
        return np.einsum("saj,saj->sa", m.prob, m.reward + s.gamma * v[m.next_state])

    def _scores(self, y: np.ndarray) -> np.ndarray:
        if self.params.scaling == "none":
            # One affine map for every state: |y| <= max|r| times the effective horizon of the signal.
            g, h = self.setting.gamma, self.setting.max_steps
            steps = 1.0 if self.params.signal == "immediate" else min(h, 1.0 / (1.0 - g) if g < 1 else h)
            bound = max(float(np.abs(self.mdp.reward).max()), 1e-12) * steps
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
        """The deterministic policy of highest weight (factored: each state's argmax of G; ties: the first)."""
        m = self.mdp
        pol = np.full((m.n_states, m.n_actions), 1.0 / m.n_actions)
        actions = self.G.argmax(axis=1) if self.form == "factored" else self._actions_of(int(np.argmax(self.logw)))
        pol[self.live] = np.eye(m.n_actions)[actions[self.live]]
        return pol

    def _actions_of(self, expert: int) -> np.ndarray:
        """Policy `expert`'s action in every state (S,), 0 in terminal ones."""
        actions = np.zeros(self.mdp.n_states, dtype=np.int64)
        actions[self.live] = (expert // self.mdp.n_actions ** np.arange(len(self.live))) % self.mdp.n_actions
        return actions

    def behaviour_estimate(self, gamma: float, max_steps: int, episode: int) -> tuple[float, float, float | None]:
        """The rounds' value with the weights held: exact when enumerated within EXACT_LIMIT, else simulated."""
        m, n = self.mdp, self.params.n
        size = m.n_states * len(self.logw) if self.form == "enumerate" else EXACT_LIMIT + 1
        if size * max_steps <= EXACT_LIMIT and size <= EXACT_STATES_POLICIES:
            a, policies = m.n_actions, np.arange(len(self.logw))
            table = np.zeros((m.n_states, len(self.logw)), dtype=np.int64)  # policy i's action in s, i on axis 1
            table[self.live] = (policies[None, :] // a ** np.arange(len(self.live))[:, None]) % a
            return (*exact_value(m, table, self.w / self.cumulative[-1], n, gamma, max_steps), None)
        live_pos = np.full(m.n_states, -1, dtype=np.int64)
        live_pos[self.live] = np.arange(len(self.live))
        cumulative = self.cumulative if self.form == "enumerate" else np.ones(1)
        law = RoundLaw(self.form == "factored", cumulative, live_pos, self.G, self.params.eta, n, gamma, max_steps)
        entropy, key = self._simulation
        seq = np.random.SeedSequence(entropy, spawn_key=(*key, 1, episode))
        return simulated_value(model_of(m), law, seq, simulated_episodes(max_steps))

    def marginal(self) -> np.ndarray:
        """The marginal policy of the current distribution over policies: q_s(a) = P_{i ~ p}(pi_i(s) = a)."""
        m = self.mdp
        if self.form == "factored":
            return softmax_rows(self.params.eta * self.G)
        pol = np.full((m.n_states, m.n_actions), 1.0 / m.n_actions)
        tensor, n_live = self._tensor(self.w / self.cumulative[-1]), len(self.live)
        for k, s in enumerate(self.live):
            pol[s] = tensor.sum(axis=tuple(j for j in range(n_live) if j != n_live - 1 - k))
        return pol

    def _tensor(self, flat: np.ndarray) -> np.ndarray:
        """A flat (N,) array over policies as a view of shape (A,) * L; live state k is axis L - 1 - k."""
        return flat.reshape((self.mdp.n_actions,) * len(self.live))

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        if self.form == "factored" and self.fixed_x is not None and self.compiled:
            return self._run_compiled(first, count)
        m, s, model = self.mdp, self.setting, model_of(self.mdp)
        out = episode_buffers(count)
        actions = np.zeros(m.n_states, dtype=np.int64)
        visits = np.zeros(m.n_states, dtype=np.int64)
        acc = np.zeros(3)  # return, discounted return, discount scale: carried across the rounds of an episode
        for e in range(count):
            state, t = first_state(model, self.rng), 0
            acc[:] = (0.0, 0.0, 1.0)
            while True:
                marginal = self.marginal() if self.params.signal == "q-pi" else None
                x = self.fixed_x if marginal is None else self._scores(self._signal(marginal))
                before = self._distribution()
                if self.form == "enumerate":
                    c = self.cumulative
                    expert = min(int(np.searchsorted(c, uniform(self.rng) * c[-1], side="right")), len(c) - 1)
                    actions[self.live] = (expert // m.n_actions ** np.arange(len(self.live))) % m.n_actions
                else:
                    actions[:] = -1  # sampled at first visit: the same law as sampling the whole product policy now
                visits[:] = 0
                n = min(self.params.n, s.max_steps - t)
                state, steps, done = play_round(
                    model, state, actions, self.G, self.params.eta, n, s.gamma, self.rng, visits, acc
                )
                t += steps
                self._update(x, visits, steps, actions, before, first + e)
                if done or t >= s.max_steps:
                    break
            out["return"][e], out["discounted_return"][e], out["steps"][e] = acc[0], acc[1], t
            out["goal"][e] = m.goal[state]
            out["train_return"][e] = acc[0]
        return out

    def _run_compiled(self, first: int, count: int) -> dict[str, np.ndarray]:
        """The factored form with a fixed signal: whole episodes, rounds and their updates in one compiled kernel."""
        m, s = self.mdp, self.setting
        capacity = count * -(-s.max_steps // self.params.n)
        log = np.zeros((capacity, len(EXPERTS.columns)))
        stats = np.array([self.rounds, self.alg_loss, self.abs_sum, self.sum_max])
        h = FactoredHyper(self.params.eta, self.params.n, s.gamma, s.max_steps, self.log_n_experts)
        out, episodes = episode_log(count, np.zeros((0, 3), dtype=np.int64))
        rows = run_factored(model_of(m), self.G, self.fixed_x, h, first, self.rng, stats, episodes, log)
        self.rounds, self.alg_loss, self.abs_sum, self.sum_max = int(stats[0]), *map(float, stats[1:])
        self._rows.append(log[:rows])
        return out

    def drain_logs(self) -> dict[str, list[tuple]]:
        chunks, self._rows = self._rows, []
        rows: list[tuple] = []
        for chunk in chunks:
            if isinstance(chunk, tuple):
                rows.append(chunk)
            else:  # a block of the compiled kernel: round, episode and steps are whole numbers
                rows += [(int(r[0]), int(r[1]), int(r[2]), *map(float, r[3:])) for r in chunk.tolist()]
        return {EXPERTS.file: rows}

    # -- one MWU round -------------------------------------------------------------------------------------------------
    def _distribution(self) -> np.ndarray:
        """p_t before the round: weights over policies (N,) when enumerated (p = w / W), per-state marginals (S, A)
        when factored."""
        return self.w if self.form == "enumerate" else softmax_rows(self.params.eta * self.G)

    def _update(
        self, x: np.ndarray, visits: np.ndarray, steps: int, actions: np.ndarray, before: np.ndarray, episode: int
    ) -> None:
        eta = self.params.eta
        states = np.flatnonzero(visits)
        weight = visits[states] / steps  # N_t(s) / n_t
        xs = x[states]  # (k, A)
        sampled = 1.0 - 2.0 * float(weight @ xs[np.arange(len(states)), actions[states]])
        if self.form == "enumerate":
            # l_t(i) = 1 - 2 sum_k w_k x_k(pi_i(s_k)) depends only on the actions in the visited states: compute it
            # (and its factor) on their axes alone, then broadcast the factor over every policy.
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
            factor = np.zeros(loss.size)
            update(factor, loss.ravel(), eta, self.rule)
            tensor = self._tensor(self.logw)
            tensor += factor.reshape(loss.shape)
            np.subtract(self.logw, self.logw.max(), out=self.w)
            np.exp(self.w, out=self.w)
            np.cumsum(self.w, out=self.cumulative)
        else:
            q = before[states]  # independent per-state choices under the product law
            mean = weight @ np.einsum("ka,ka->k", q, xs)
            var = (weight**2) @ (np.einsum("ka,ka->k", q, xs**2) - np.einsum("ka,ka->k", q, xs) ** 2)
            expected = 1.0 - 2.0 * float(mean)
            second = expected**2 + 4.0 * float(var)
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


@njit(cache=True)
def play_round(model, s, actions, G, eta, n, gamma, rng, visits, acc):  # pragma: no cover - compiled
    """Follow one deterministic policy for up to n steps from s; actions[s] == -1 is drawn from softmax(eta G[s]).

    Counts visits (S,) of the states acted in, adds to acc = (return, discounted return, scale) of the episode;
    returns (state, steps, episode ended).
    """
    w = np.zeros(G.shape)
    t, tallied = 0, (acc[0], acc[1], acc[2], 0.0)
    while t < n:
        if actions[s] < 0:
            actions[s] = sample_row(w, s, softmax_row(G, s, eta, w), rng)
        a = actions[s]
        j, s2 = step(model, s, a, rng)
        r = model.reward[s, a, j]
        tallied = tally(tallied, r, r, gamma)
        visits[s] += 1
        s = s2
        t += 1
        if model.terminal[s]:
            break
    acc[0], acc[1], acc[2] = tallied[0], tallied[1], tallied[2]
    return s, t, bool(model.terminal[s])


class FactoredHyper(NamedTuple):
    """The factored kernel's numbers (log_n: ln N of the bound, N = |A|^L)."""

    eta: float
    n: int
    gamma: float
    max_steps: int
    log_n: float


@njit(cache=True)
def run_factored(model, G, x, h, first, rng, stats, episodes, log):  # pragma: no cover - compiled
    """Episodes of factored policy experts with fixed scores x (S, A), one per entry of `episodes` (the episode
    log); one row per round into log; returns the rows.

    stats = (rounds, sum_t p_t.l_t, sum_t p_t.l_t^2, sum_s max_a G(s, a)) is carried across calls. The law of each
    round is the product of the per-state softmaxes of eta G, drawn state by state at first visit.
    """
    n_states, n_actions = G.shape
    actions = np.full(n_states, -1, dtype=np.int64)
    visits = np.zeros(n_states, dtype=np.int64)
    order = np.zeros(h.n, dtype=np.int64)  # the states acted in this round, in order of first visit
    q = np.zeros((h.n, n_actions))  # and their q_s before the round
    w = np.zeros(G.shape)
    rows = 0
    for e in range(episodes.ret.shape[0]):
        s, t, acc = first_state(model, rng), 0, NEW_EPISODE
        while True:
            k, steps, done = 0, 0, False
            while steps < min(h.n, h.max_steps - t):
                if actions[s] < 0:
                    total = softmax_row(G, s, h.eta, w)  # q_s = softmax(eta G(s, .))
                    actions[s] = sample_row(w, s, total, rng)
                    for b in range(n_actions):
                        q[k, b] = w[s, b] / total
                    order[k] = s
                    k += 1
                a = actions[s]
                j, s2 = step(model, s, a, rng)
                acc = tally(acc, model.reward[s, a, j], model.reward[s, a, j], h.gamma)
                visits[s] += 1
                s = s2
                steps += 1
                if model.terminal[s]:
                    done = True
                    break
            t += steps
            _score_round(G, x, h, stats, (order, q, k), actions, visits, steps, log, rows)
            log[rows, 1] = first + e
            rows += 1
            if done or t >= h.max_steps:
                break
        end_episode(episodes, e, acc, t, model, s)
    return rows


@njit(cache=True, inline="always")
def _score_round(G, x, h, stats, picked, actions, visits, steps, log, row):  # pragma: no cover - compiled
    """A round's losses and update: l_t(i) = 1 - 2 sum_s (N_t(s)/n_t) x_t(s, pi_i(s)), G(s, .) += 2 (N_t(s)/n_t)
    x_t(s, .) for the k states of picked = (order, q, k), acted in (first visit first) with q_s before the round;
    the round's row of experts.csv (but its episode) into log[row]."""
    order, q, k = picked
    sampled, mean, var = 0.0, 0.0, 0.0
    for i in range(k):
        v = order[i]
        wv = visits[v] / steps
        sampled += wv * x[v, actions[v]]
        m1, m2 = 0.0, 0.0
        for b in range(G.shape[1]):
            m1 += q[i, b] * x[v, b]
            m2 += q[i, b] * x[v, b] * x[v, b]
        mean += wv * m1
        var += wv * wv * (m2 - m1 * m1)
        old = max_row(G, v)
        for b in range(G.shape[1]):
            G[v, b] += 2.0 * wv * x[v, b]
        stats[3] += max_row(G, v) - old
        actions[v] = -1
        visits[v] = 0
    expected = 1.0 - 2.0 * mean
    stats[0] += 1.0
    stats[1] += expected
    stats[2] += expected * expected + 4.0 * var  # E_p[l^2]: the states' choices are independent
    log[row, 0], log[row, 2], log[row, 3], log[row, 4] = stats[0], steps, 1.0 - 2.0 * sampled, expected
    log[row, 5] = stats[1] - (stats[0] - stats[3])  # regret against min_i L(i) = T - sum_s max_a G
    log[row, 6] = h.eta * stats[2] + h.log_n / h.eta  # AHK Theorem 2.3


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


def check(mdp: TabularMDP, params: PolicyExpertsParams, setting: Setting, source: str) -> None:
    """Refuse, before running, a maze with too many policies to enumerate under the linear update."""
    choose_form(mdp, params, source)


SPEC = MethodSpec(
    name="policy-experts",
    params=PolicyExpertsParams,
    build=PolicyExperts,
    summary="every deterministic policy an MWU expert, rounds of n steps, max-min scaled losses (paper §4.1)",
    check=check,
    logs=(EXPERTS,),
    figures=(FigureSpec("regret", EXPERTS.file, "regret vs the theorem's bound", draw_regret),),
    warnings=eta_warnings,
)
