"""§4.1 policy experts: factorization, the theorem in real runs, the paper's blind spot and its fix, size limits."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import GRIDWORLD4, ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from mwurl_cli.errors import MwurlError
from mwurl_cli.methods import Setting
from mwurl_cli.methods.base import model_of
from mwurl_cli.methods.kernels.policy_experts import q_pi_scores, score_round
from mwurl_cli.methods.mwu import softmax_rows
from mwurl_cli.methods.policy_experts import EXPERTS, FactoredHyper, PolicyExpertsParams, build
from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import Rewards, build_mdp, evaluate_policy, optimal_values, uniform_policy

TINY = build_mdp(load_maze(ROOT / "mazes" / "tiny.txt"), rewards=Rewards(step=-1, goal=0, hole=-10))


def make(mdp=TINY, max_steps=30, seed=0, **params):
    return build(mdp, PolicyExpertsParams(**params), Setting(1.0, max_steps, 100), np.random.SeedSequence([seed, 0]))


def test_enumerated_exponential_weights_factorize_exactly():
    agent = make(update="exp", form="enumerate", eta=0.3, n=4, signal="q-pi")
    agent.run_episodes(0, 400)
    assert agent.rounds >= 400
    np.testing.assert_allclose(agent.policy(), softmax_rows(agent.params.eta * agent.G), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "update, form, signal",
    [
        ("linear", "enumerate", "immediate"),
        ("linear", "enumerate", "q-star"),
        ("exp", "enumerate", "q-pi"),
        ("exp", "factored", "immediate"),
        ("exp", "factored", "q-star"),
        ("exp", "factored", "q-pi"),
    ],
)
def test_regret_never_exceeds_the_bound(update, form, signal):
    agent = make(update=update, form=form, signal=signal, eta=0.4, n=3)
    agent.run_episodes(0, 80)
    rows = EXPERTS.named(agent.drain_logs()["experts.csv"])
    regret = np.array([r["regret"] for r in rows])
    bound = np.array([r["bound"] for r in rows])
    assert len(rows) == agent.rounds >= 80
    assert (regret <= bound + 1e-9).all()
    assert all(
        -1 - 1e-12 <= r["sampled_loss"] <= 1 + 1e-12 and -1 - 1e-12 <= r["expected_loss"] <= 1 + 1e-12 for r in rows
    )


def test_regret_is_against_the_true_best_policy_when_enumerated():
    """The leader's cumulative loss from G equals the minimum over all 256 enumerated cumulative losses."""
    agent = make(update="linear", form="enumerate", signal="q-star", eta=0.2, n=5)
    total = np.zeros(len(agent.logw))
    original = agent._update

    def spy(x, visits, steps, actions, before, episode):
        states = np.flatnonzero(visits)
        w = visits[states] / steps
        cols = np.searchsorted(agent.live, states)
        digits = (np.arange(len(total))[:, None] // 4 ** np.arange(len(agent.live))) % 4  # policy i's actions
        total[:] += 1 - 2 * sum(wi * x[s][digits[:, k]] for wi, s, k in zip(w, states, cols, strict=True))
        original(x, visits, steps, actions, before, episode)

    agent._update = spy
    agent.run_episodes(0, 20)
    np.testing.assert_allclose(total.min(), agent.rounds - agent.G.max(axis=1)[agent.live].sum(), atol=1e-9)


def test_immediate_signal_is_blind_on_the_4x4_gridworld():
    """Every move costs -1 in Example 4.1, so no state is informative: the paper's loss is 0 and nothing is learned."""
    mdp = build_mdp(parse_maze(GRIDWORLD4), rewards=Rewards(step=-1, goal=-1))
    agent = make(mdp, max_steps=100, update="exp", signal="immediate", eta=0.4)
    agent.run_episodes(0, 200)
    np.testing.assert_array_equal(agent.policy(), uniform_policy(mdp))


def test_q_star_signal_converges_to_an_optimal_policy():
    mdp = build_mdp(parse_maze(GRIDWORLD4), rewards=Rewards(step=-1, goal=-1))
    agent = make(mdp, max_steps=100, update="exp", signal="q-star", eta=0.4, n=10)
    gap0 = optimal_values(mdp, 1.0, 100)[0][mdp.start] - evaluate_policy(mdp, agent.policy(), 1.0, 100).value
    agent.run_episodes(0, 300)
    gap = optimal_values(mdp, 1.0, 100)[0][mdp.start] - evaluate_policy(mdp, agent.policy(), 1.0, 100).value
    assert gap0 > 5 and gap < 1e-3


def test_linear_update_above_the_cap_is_refused_with_the_count():
    mdp = build_mdp(parse_maze(GRIDWORLD4))
    with pytest.raises(
        MwurlError,
        match=r"14 non-terminal states, so policy-experts would enumerate 4\^14 = 2.68e\+08 policies.*update: exp",
    ):
        make(mdp, update="linear")
    assert make(mdp, update="exp").form == "factored"
    with pytest.raises(MwurlError, match="form: factored needs update: exp"):
        make(update="linear", form="factored")


def test_factored_form_runs_on_a_maze_with_far_more_policies_than_floats():
    mdp = build_mdp(load_maze(ROOT / "mazes" / "maze50.txt"))
    agent = make(mdp, max_steps=200, update="exp", eta=0.2, signal="q-star")
    assert agent.form == "factored" and agent.log_n_experts > 1000  # N = 4^1393: far beyond a float
    agent.run_episodes(0, 3)
    rows = EXPERTS.named(agent.drain_logs()["experts.csv"])
    assert all(np.isfinite(r["bound"]) and r["regret"] <= r["bound"] for r in rows)
    with pytest.raises(MwurlError, match=r"policy-experts would enumerate 4\^\d+ = [\d.]+e\+\d+ policies"):
        make(mdp, update="linear")


def _enumerated_at(G, eta, **params):
    """An enumerated agent whose weights are those of G: logw(i) = eta sum_s G(s, pi_i(s)) (the exponential rule's
    weights after any rounds that summed to G, up to a constant)."""
    agent = make(update="exp", form="enumerate", eta=eta, **params)
    agent.G[:] = G
    policies = np.arange(len(agent.logw))
    for k, s in enumerate(agent.live):
        agent.logw += eta * G[s, (policies // TINY.n_actions**k) % TINY.n_actions]
    agent.w[:] = np.exp(agent.logw - agent.logw.max())
    agent.cumulative[:] = np.cumsum(agent.w)
    return agent


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.05, 2.0), st.sampled_from(["max-min", "none"]))
def test_one_round_scores_alike_in_both_forms(seed, eta, scaling):
    """The two forms of the exponential rule are one distribution over policies: from the same G and the same round
    (states visited, their counts and the actions taken), the kernel's row of experts.csv (sampled and expected
    loss, regret, bound) and its G after the round equal the enumerated form's to 1e-12."""
    rng = np.random.default_rng(seed)
    G = np.where(TINY.terminal[:, None], 0.0, rng.uniform(0, 3, (TINY.n_states, TINY.n_actions)))
    agent = _enumerated_at(G, eta, signal="q-star", scaling=scaling, n=6)
    before = (5, float(rng.uniform(-5, 5)), float(rng.uniform(0, 5)))  # rounds, sum p.l and the bound's sum so far
    agent.rounds, agent.alg_loss, agent.abs_sum = before
    order = rng.permutation(agent.live)[: rng.integers(1, len(agent.live) + 1)]
    visits = np.zeros(TINY.n_states, dtype=np.int64)
    visits[order] = rng.integers(1, 4, len(order))
    actions = np.zeros(TINY.n_states, dtype=np.int64)
    actions[order] = rng.integers(0, TINY.n_actions, len(order))
    steps, x = int(visits.sum()), agent.fixed_x
    agent._update(x, visits.copy(), steps, actions.copy(), agent.w.copy(), episode=3)

    h = FactoredHyper(eta, 6, 1.0, 30, agent.log_n_experts, False, scaling == "max-min", agent._bound())
    q = softmax_rows(eta * G)[order]
    stats = np.array([*map(float, before), G.max(axis=1)[agent.live].sum()])
    log, G_f = np.zeros((1, len(EXPERTS.columns))), G.copy()
    score_round(G_f, x, h, stats, (order, q, len(order)), actions, visits, steps, log, 0)
    row = np.array(agent._rows[-1], dtype=float)
    np.testing.assert_allclose(np.delete(log[0], 1), np.delete(row, 1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(G_f, agent.G, rtol=1e-12, atol=1e-12)
    assert (visits == 0).all() and (actions[order] == -1).all()  # the kernel's scratch reset for the next round


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.05, 2.0), st.sampled_from(["max-min", "none"]))
def test_the_kernels_q_pi_is_the_exact_q_of_the_marginal(seed, eta, scaling):
    """The factored kernel's q-pi scores, recomputed at every round, equal the numpy signal of the enumerated form
    (policy evaluation of softmax(eta G) over max_steps - 1 steps, then the scaling) to 1e-12."""
    rng = np.random.default_rng(seed)
    G = np.where(TINY.terminal[:, None], 0.0, rng.uniform(0, 3, (TINY.n_states, TINY.n_actions)))
    agent = _enumerated_at(G, eta, signal="q-pi", scaling=scaling)
    np.testing.assert_allclose(agent.marginal(), softmax_rows(eta * G), rtol=0, atol=1e-12)
    expected = agent._scores(agent._signal(agent.marginal()))
    h = FactoredHyper(eta, 4, 1.0, 30, agent.log_n_experts, True, scaling == "max-min", agent._bound())
    x, w = np.zeros_like(G), np.zeros_like(G)
    q_pi_scores(model_of(TINY), G, h, w, x)
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-12)


def test_same_seed_same_rounds():
    a, b = make(update="linear", seed=4), make(update="linear", seed=4)
    a.run_episodes(0, 30)
    b.run_episodes(0, 30)
    assert a.drain_logs() == b.drain_logs()
    np.testing.assert_array_equal(a.logw, b.logw)


@settings(max_examples=15, deadline=None)
@given(
    st.floats(0.01, 0.99),
    st.integers(1, 12),
    st.integers(0, 10**6),
    st.sampled_from(["linear", "exp"]),
    st.sampled_from(["immediate", "q-star", "q-pi"]),
)
def test_long_runs_keep_weights_finite_and_losses_in_range(eta, n, seed, rule, signal):
    agent = make(update=rule, form="enumerate", eta=eta, n=n, signal=signal, seed=seed)
    agent.run_episodes(0, 60)
    rows = EXPERTS.named(agent.drain_logs()["experts.csv"])
    assert np.isfinite(agent.logw).all()
    np.testing.assert_allclose(agent.policy().sum(axis=1), 1.0)
    assert all(abs(r["sampled_loss"]) <= 1 + 1e-12 and abs(r["expected_loss"]) <= 1 + 1e-12 for r in rows)
