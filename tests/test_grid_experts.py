"""§4.2 grid experts: the update by hand, windows step by step on a corridor, positivity, learning."""

from __future__ import annotations

import math

import numpy as np
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from mwurl_cli.methods import Setting
from mwurl_cli.methods.grid_experts import GridExperts, GridExpertsParams
from mwurl_cli.methods.kernels.grid_experts import apply_update
from mwurl_cli.methods.mwu import LINEAR
from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy, uniform_policy


def make(text="S..G\n", max_steps=20, seed=0, slip=0.0, **params):
    mdp = build_mdp(parse_maze(text), Dynamics(slip=slip), Rewards(step=-1, goal=0))
    return GridExperts(mdp, GridExpertsParams(**params), Setting(1.0, max_steps, 50), np.random.SeedSequence([seed, 0]))


def test_update_by_hand():
    logw, r_min, r_max = np.zeros((1, 4)), np.array([np.inf]), np.array([-np.inf])
    apply_update(logw, r_min, r_max, 0, 1, -3.0, 0.5, LINEAR)  # first visit: min = max, loss 0
    np.testing.assert_array_equal(logw, 0.0)
    assert not r_max[0] > r_min[0]  # no signal yet
    apply_update(logw, r_min, r_max, 0, 1, -1.0, 0.5, LINEAR)  # best so far: loss 1 - 2 (2/2) = -1
    np.testing.assert_allclose(np.exp(logw[0]), [0.5, 1.5, 0.5, 0.5])  # believer w(1 + 1/2), others w(1 - 1/2)
    apply_update(logw, r_min, r_max, 0, 2, -2.0, 0.5, LINEAR)  # middle of [-3, -1]: loss 0
    np.testing.assert_allclose(np.exp(logw[0]), [0.5, 1.5, 0.5, 0.5])
    assert (r_min[0], r_max[0]) == (-3.0, -1.0)


def reference_episode(logw, r_min, r_max, agent, steps, n, eta):
    """§4.2 written out plainly: window i sums r_i .. r_{i+n-1}, cut at the episode end, applied in order."""
    s, a, j = agent.trace[:steps].T
    r = agent.mdp.reward[s, a, j]
    for i in range(steps):
        g = float(sum(r[i : i + n]))
        r_min[s[i]] = min(r_min[s[i]], g)
        r_max[s[i]] = max(r_max[s[i]], g)
        span = r_max[s[i]] - r_min[s[i]]
        loss = 0.0 if span == 0 else 1 - 2 * (g - r_min[s[i]]) / span
        for b in range(4):
            logw[s[i], b] += math.log(1 - eta * (loss if b == a[i] else -loss))


def test_windows_step_by_step_on_a_corridor_including_cut_windows():
    agent = make(n=3, eta=0.3)
    logw, r_min, r_max = agent.logw.copy(), agent.r_min.copy(), agent.r_max.copy()
    longer = 0  # episodes with windows completed before the end as well as the n - 1 cut at it
    for e in range(40):
        out = agent.run_episodes(e, 1)
        steps = int(out["steps"][0])
        longer += steps > 3
        reference_episode(logw, r_min, r_max, agent, steps, 3, 0.3)
        np.testing.assert_allclose(agent.logw, logw, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(agent.r_min, r_min)
        np.testing.assert_array_equal(agent.r_max, r_max)
    assert 0 < longer < 40 and (agent.r_max > agent.r_min).any()


def test_truncated_episode_flushes_its_windows():
    agent = make(text="S......G\n", max_steps=4, n=3, eta=0.3)
    logw, r_min, r_max = agent.logw.copy(), agent.r_min.copy(), agent.r_max.copy()
    for e in range(10):
        agent.run_episodes(e, 1)
        reference_episode(logw, r_min, r_max, agent, 4, 3, 0.3)
    np.testing.assert_allclose(agent.logw, logw, atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.01, 0.99), st.integers(1, 8), st.integers(0, 10**6), st.sampled_from(["linear", "exp"]))
def test_weights_stay_finite_and_positive(eta, n, seed, rule):
    agent = make(text="S...\n.H..\n...G\n", max_steps=60, seed=seed, slip=0.2, eta=eta, n=n, update=rule)
    agent.run_episodes(0, 60)
    assert np.isfinite(agent.logw).all()  # log-weights finite <=> weights positive and finite
    p = agent.policy()
    np.testing.assert_allclose(p.sum(axis=1), 1.0)


def test_learns_the_open_room():
    """Over the uniform random policy's exact value (-69.9 within 100 steps), 80% or more of the way to optimal (-7)."""
    mdp = build_mdp(load_maze(ROOT / "mazes" / "open5.txt"), rewards=Rewards(step=-1, goal=0))
    lo = evaluate_policy(mdp, uniform_policy(mdp), 1.0, 100).value
    for seed in range(3):
        agent = GridExperts(
            mdp, GridExpertsParams(eta=0.1, n=5), Setting(1.0, 100, 500), np.random.SeedSequence([seed, 0])
        )
        agent.run_episodes(0, 500)
        value = evaluate_policy(mdp, agent.policy(), 1.0, 100).value
        assert value > lo + 0.8 * (-7 - lo), value
