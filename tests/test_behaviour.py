"""What a method deploys and what it does while learning: policy-experts' rounds valued exactly and by simulation,
the leader, epsilon-greedy behaviour, and both in evals.csv through the CLI."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.methods import Setting
from mwurl_cli.methods.base import model_of
from mwurl_cli.methods.policy_experts import PolicyExpertsParams, build
from mwurl_cli.methods.q_learning import QLearning, QLearningParams
from mwurl_cli.methods.rounds import RoundLaw, exact_value, simulated_value
from mwurl_cli.model.maze import load_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy

TINY = build_mdp(load_maze(ROOT / "mazes" / "tiny.txt"), Dynamics(slip=0.1), Rewards(step=-1, goal=0, hole=-10))
H, N_ROUND, GAMMA = 30, 7, 0.95


def trained(mdp=TINY, episodes=150, seed=0, **params):
    agent = build(mdp, PolicyExpertsParams(**params), Setting(GAMMA, H, episodes), np.random.SeedSequence([seed, 0]))
    agent.run_episodes(0, episodes)
    return agent


def brute_force(mdp, agent, n, gamma, horizon):
    """The round process by plain recursion over (t, s, policy), memoized: no arrays, no shared code."""
    live = list(np.flatnonzero(~mdp.terminal))
    a = mdp.n_actions
    p = agent.w / agent.w.sum()
    memo = {}

    def action(i, s):
        return (i // a ** live.index(s)) % a

    def value(t, s, i):  # i: the policy in play, None when one is drawn at t
        if t == horizon or mdp.terminal[s]:
            return 0.0, float(mdp.goal[s])
        if (t, s, i) in memo:
            return memo[(t, s, i)]
        if i is None:
            parts = [value(t, s, k) for k in range(len(p))]
            out = (sum(p[k] * v for k, (v, _) in enumerate(parts)), sum(p[k] * g for k, (_, g) in enumerate(parts)))
        else:
            v = g = 0.0
            act = action(i, s)
            for j in range(mdp.prob.shape[2]):
                q = mdp.prob[s, act, j]
                if q:
                    nxt = int(mdp.next_state[s, act, j])
                    fv, fg = value(t + 1, nxt, None if (t + 1) % n == 0 else i)
                    v += q * (mdp.reward[s, act, j] + gamma * fv)
                    g += q * fg
            out = (v, g)
        memo[(t, s, i)] = out
        return out

    return value(0, mdp.start, None)


@pytest.mark.slow
def test_the_rounds_exact_value_is_the_brute_force_over_the_256_policies():
    agent = trained(n=N_ROUND, eta=0.2)
    assert len(agent.logw) == 256 and np.ptp(agent.logw) > 0.1  # learnt, not uniform
    value, success, se = agent.behaviour_estimate(GAMMA, H, 150)
    bv, bs = brute_force(TINY, agent, N_ROUND, GAMMA, H)
    assert se is None and abs(value - bv) < 1e-9 and abs(success - bs) < 1e-9
    # and it is not the deployed (marginal) policy's value: a policy kept for a round can loop
    assert evaluate_policy(TINY, agent.policy(), GAMMA, H).value > value + 1


@pytest.mark.slow
def test_the_exact_value_is_what_the_method_s_own_rounds_return_on_average():
    """With eta so small that the weights stay put, the method's own episodes are draws of the round process."""
    agent = trained(episodes=1, n=N_ROUND, eta=1e-12)
    value, _, _ = agent.behaviour_estimate(GAMMA, H, 1)
    out = agent.run_episodes(1, 6000)["discounted_return"]
    assert abs(out.mean() - value) < 4 * out.std() / np.sqrt(len(out)), (out.mean(), value)


def test_the_simulation_agrees_with_the_exact_value_and_with_a_longer_one():
    agent = trained(n=N_ROUND, eta=0.2)
    exact = exact_value(TINY, *_table(agent), N_ROUND, GAMMA, H)
    live_pos = np.full(TINY.n_states, -1, dtype=np.int64)
    live_pos[agent.live] = np.arange(len(agent.live))
    law = RoundLaw(False, agent.cumulative, live_pos, agent.G, 0.2, N_ROUND, GAMMA, H)
    v, s, se = simulated_value(model_of(TINY), law, np.random.SeedSequence(5), 20000)
    assert abs(v - exact[0]) < 4 * se and abs(s - exact[1]) < 0.02
    # the factored form (exp, any maze) is simulated: its estimate agrees with one 25 times longer
    open5 = build_mdp(load_maze(ROOT / "mazes" / "open5.txt"), Dynamics(slip=0.2), Rewards(step=-1, goal=0))
    big = trained(open5, episodes=100, update="exp", form="factored", signal="q-star", n=5, eta=0.3)
    first = big.behaviour_estimate(GAMMA, H, 100)
    v1, _, se1 = first
    law = RoundLaw(True, np.ones(1), np.zeros(open5.n_states, dtype=np.int64), big.G, 0.3, 5, GAMMA, H)
    v2, _, se2 = simulated_value(model_of(open5), law, np.random.SeedSequence(11), 50000)
    assert se1 is not None and se1 > 0 and abs(v1 - v2) < 4 * np.hypot(se1, se2), (v1, se1, v2, se2)
    assert big.behaviour_estimate(GAMMA, H, 100) == first  # seeded: the same estimate again


def _table(agent):
    n = len(agent.logw)
    table = np.zeros((agent.mdp.n_states, n), dtype=np.int64)
    for i in range(n):
        table[:, i] = agent._actions_of(i)
    return table, agent.w / agent.w.sum()


@pytest.mark.parametrize("form", ["enumerate", "factored"])
def test_deploy_leader_is_the_policy_of_highest_weight(form):
    agent = trained(n=N_ROUND, eta=0.2, update="exp", form=form, deploy="leader")
    pol = agent.policy()
    assert set(np.unique(pol[agent.live])) == {0.0, 1.0}  # deterministic in every live state
    chosen = pol[agent.live].argmax(axis=1)
    if form == "enumerate":
        best = int(np.argmax(agent.logw))
        assert agent.logw[best] == agent.logw.max() and (chosen == agent._actions_of(best)[agent.live]).all()
    else:  # the product policy of highest weight: each state's highest G
        assert (agent.G[agent.live, chosen] == agent.G[agent.live].max(axis=1)).all()
    assert not np.allclose(agent.marginal(), pol)


def test_q_learning_behaves_epsilon_greedily_and_deploys_the_greedy_policy():
    agent = QLearning(
        TINY,
        QLearningParams(epsilon=0.3, epsilon_final=0.1, epsilon_decay=100),
        Setting(GAMMA, H, 200),
        np.random.SeedSequence([0, 0]),
    )
    agent.run_episodes(0, 50)
    greedy, acting = agent.policy(), agent.behaviour(50)
    eps = 0.3 + (0.1 - 0.3) * 0.5
    np.testing.assert_allclose(acting, eps / 4 + (1 - eps) * greedy)
    np.testing.assert_allclose(agent.behaviour(500), 0.1 / 4 + 0.9 * greedy)


@pytest.mark.slow
def test_evals_csv_holds_both_through_the_cli(tmp_path):
    result = CliRunner().invoke(
        app,
        [
            "run",
            str(ROOT / "configs" / "policy-experts.yaml"),
            "--out",
            str(tmp_path),
            "--set",
            "methods.policy-experts.deploy=leader",
            "--seeds",
            "2",
        ],
    )
    assert result.exit_code == 0, result.output
    (run_dir,) = list(tmp_path.iterdir())
    ev = read_csv(run_dir / "evals.csv")
    assert np.isnan(ev["behaviour_se"]).all()  # enumerated and small: exact
    last = ev["episode"] == ev["episode"].max()
    assert (ev["behaviour_value"][last] != ev["value"][last]).all()
    assert "behaviour" in result.output and "deployed" in result.output
