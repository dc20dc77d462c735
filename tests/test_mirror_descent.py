"""Exact policy mirror descent: its exact values, its monotone improvement and Theorem 16's bound at every update."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT, write
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.methods import Setting
from mwurl_cli.methods.mirror_descent import (
    MIRROR,
    MirrorDescent,
    MirrorDescentParams,
    exact_q,
    optimal_v,
    reward_range,
)
from mwurl_cli.model.maze import load_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy, uniform_policy, value_iteration

MAZES = {
    "maze10": build_mdp(load_maze(ROOT / "mazes" / "maze10.txt")),
    "cliff": build_mdp(load_maze(ROOT / "mazes" / "cliff.txt")),
    "open5 slippery": build_mdp(load_maze(ROOT / "mazes" / "open5.txt"), Dynamics(slip=0.2), Rewards(goal=5)),
}


@pytest.mark.parametrize("name", MAZES)
def test_the_exact_values_are_the_long_horizon_limit_and_the_optimum(name):
    mdp, gamma = MAZES[name], 0.9
    horizon = math.ceil(math.log(1e-15) / math.log(gamma))  # gamma^H |r| / (1 - gamma) far below 1e-9
    random = uniform_policy(mdp)
    v, q = exact_q(mdp, random, gamma)
    np.testing.assert_allclose(v, evaluate_policy(mdp, random, gamma, horizon).values, atol=1e-9)
    np.testing.assert_allclose((random * q).sum(axis=1), v, atol=1e-9)
    np.testing.assert_allclose(optimal_v(mdp, gamma), value_iteration(mdp, gamma, tol=1e-13)[0], atol=1e-9)


@pytest.mark.parametrize("name", MAZES)
def test_every_update_improves_and_stays_within_theorem_16(name):
    """Softmax NPG improves the policy in every state at every update (AKLM 2021, Lemma 15), and the gap at the
    start never exceeds log|A| / (eta t) + (r_max - r_min) / ((1 - gamma)^2 t); it reaches the optimum."""
    mdp, gamma = MAZES[name], 0.9
    agent = MirrorDescent(mdp, MirrorDescentParams(eta=0.5), Setting(gamma, 200, 400), np.random.SeedSequence(0))
    before = exact_q(mdp, agent.policy(), gamma)[0]
    for t in range(400):
        agent._update(t)
        after = exact_q(mdp, agent.policy(), gamma)[0]
        assert (after >= before - 1e-9).all()
        before = after
    rows = MIRROR.named(agent.drain_logs()[MIRROR.file])
    assert [r["iteration"] for r in rows] == list(range(1, 401))
    for r in rows:
        bound = math.log(4) / (0.5 * r["iteration"]) + reward_range(mdp) / ((1 - gamma) ** 2 * r["iteration"])
        assert r["bound"] == pytest.approx(bound, rel=1e-12)
        assert 0 <= r["gap"] + 1e-12 and r["gap"] <= r["bound"]
    assert rows[-1]["gap"] < 1e-6


@settings(max_examples=20, deadline=None)
@given(st.floats(0.01, 20.0), st.floats(0.5, 0.99), st.integers(0, 2**32 - 1))
def test_the_bound_holds_for_any_step_size_and_discount(eta, gamma, seed):
    rng = np.random.default_rng(seed)
    mdp = build_mdp(load_maze(ROOT / "mazes" / "tiny.txt"), Dynamics(slip=float(rng.uniform(0, 0.5))))
    agent = MirrorDescent(mdp, MirrorDescentParams(eta=eta), Setting(gamma, 50, 60), np.random.SeedSequence(seed))
    out = agent.run_episodes(0, 60)
    assert len(out["return"]) == 60 and (out["steps"] >= 1).all()
    rows = MIRROR.named(agent.drain_logs()[MIRROR.file])
    assert all(r["gap"] <= r["bound"] for r in rows) and [r["episode"] for r in rows] == list(range(60))


def test_a_run_is_the_same_however_the_runner_cuts_it():
    mdp = MAZES["maze10"]
    agents = [MirrorDescent(mdp, MirrorDescentParams(), Setting(0.9, 200, 30), np.random.SeedSequence(3)) for _ in "ab"]
    whole = agents[0].run_episodes(0, 30)
    parts = [agents[1].run_episodes(0, 7), agents[1].run_episodes(7, 23)]
    for key, value in whole.items():
        np.testing.assert_array_equal(value, np.concatenate([p[key] for p in parts]))
    assert agents[0].drain_logs() == agents[1].drain_logs()


def test_gamma_one_and_too_many_states_are_refused_in_one_line(tmp_path):
    config = "name: m\nmazes: [{maze}]\ngamma: {gamma}\nepisodes: 5\nmethods:\n  mirror-descent: {{}}\n"
    plain = write(tmp_path / "a.yaml", config.format(maze=ROOT / "mazes" / "tiny.txt", gamma=1.0))
    result = CliRunner().invoke(app, ["check", str(plain)])
    assert result.exit_code == 2 and "mirror-descent needs gamma < 1" in result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    field = write(tmp_path / "field.txt", "S" + "." * 49 + "\n" + ("." * 50 + "\n") * 48 + "." * 49 + "G\n")
    big = write(tmp_path / "b.yaml", config.format(maze=field, gamma=0.9))
    result = CliRunner().invoke(app, ["check", str(big)])
    assert result.exit_code == 2 and "exact values of 2500 states" in result.output, result.output


def _npg_by_hand(mdp, gamma: float, eta: float, updates: int) -> list[float]:
    """The gap V*(rho) - V_t(rho) after each update of softmax natural policy gradient, written from AKLM 2021's
    statement alone (§5.3): pi_{t+1}(a|s) proportional to pi_t(a|s) exp(eta A_t(s, a) / (1 - gamma)), pi_0
    uniform, with A_t the exact advantage of pi_t; every value by a dense linear solve of loops over the model's
    outcomes, and V* by value iteration run to a fixed point."""
    n, k = mdp.n_states, mdp.n_actions
    outcomes = [
        [[(mdp.prob[s, a, j], mdp.next_state[s, a, j], mdp.reward[s, a, j]) for j in range(mdp.prob.shape[2])]
         for a in range(k)]
        for s in range(n)
    ]  # fmt: skip

    def q_of(v):
        return np.array(
            [[sum(p * (r + gamma * v[t]) for p, t, r in outcomes[s][a]) for a in range(k)] for s in range(n)]
        )

    def v_of(pi):
        m, r = np.eye(n), np.zeros(n)
        for s in range(n):
            for a in range(k):
                for p, t, reward in outcomes[s][a]:
                    m[s, t] -= gamma * pi[s, a] * p
                    r[s] += pi[s, a] * p * reward
        return np.linalg.solve(m, r)

    v_star = np.zeros(n)
    for _ in range(5000):
        v_star = q_of(v_star).max(axis=1)
    start = mdp.start
    pi, gaps = np.full((n, k), 1.0 / k), []
    for _ in range(updates):
        v = v_of(pi)
        pi = pi * np.exp(eta * (q_of(v) - v[:, None]) / (1 - gamma))
        pi /= pi.sum(axis=1, keepdims=True)
        gaps.append(v_star[start] - v_of(pi)[start])
    return gaps


CLIFF = build_mdp(
    load_maze(ROOT / "mazes" / "cliff.txt"),
    Dynamics(cliff="terminate", slip=0.1),
    Rewards(step=-1, goal=-1, cliff=-100),
)


@pytest.mark.parametrize("name, gamma, eta", [("maze10", 0.9, 0.5), ("open5 slippery", 0.8, 2.0), ("cliff", 0.5, 10.0)])
def test_the_gaps_are_those_of_softmax_npg_written_from_the_theorem(name, gamma, eta):
    """mwurl's updates against an independent implementation: the same gap after every update, to 1e-12, and t
    times the gap within Theorem 16's constant log|A| / eta + (r_max - r_min) / (1 - gamma)^2 at every update."""
    mdp = {**MAZES, "cliff": CLIFF}[name]
    agent = MirrorDescent(mdp, MirrorDescentParams(eta=eta), Setting(gamma, 200, 60), np.random.SeedSequence(0))
    for t in range(60):
        agent._update(t)
    rows = MIRROR.named(agent.drain_logs()[MIRROR.file])
    np.testing.assert_allclose([r["gap"] for r in rows], _npg_by_hand(mdp, gamma, eta, 60), rtol=0, atol=1e-12)
    possible = mdp.reward[mdp.prob > 0]
    span = max(possible.max(), 0.0) - min(possible.min(), 0.0)
    constant = math.log(mdp.n_actions) / eta + span / (1 - gamma) ** 2
    assert all(r["iteration"] * r["gap"] <= constant for r in rows)


def test_the_bound_needs_its_range_factor_and_the_test_would_see_it_missing():
    """On the terminating cliff (rewards -1 and -100) at gamma 0.5 and eta 10, t x gap reaches 15: above the bound
    without the (r_max - r_min) factor (log 4 / 10 + 1 / (1 - gamma)^2 = 4.14, the theorem's rewards-in-[0, 1]
    form), within the bound in the maze's units (400). A bound with the factor left out would fail here."""
    agent = MirrorDescent(CLIFF, MirrorDescentParams(eta=10.0), Setting(0.5, 200, 100), np.random.SeedSequence(0))
    for t in range(100):
        agent._update(t)
    rows = MIRROR.named(agent.drain_logs()[MIRROR.file])
    worst = max(r["iteration"] * r["gap"] for r in rows)
    assert worst > math.log(4) / 10 + 1 / 0.5**2
    assert all(r["gap"] <= r["bound"] for r in rows) and reward_range(CLIFF) == 100
