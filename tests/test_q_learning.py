"""Q-learning: the update of §2.3, terminal and truncation semantics, random ties, seeds, and learning."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import CORRIDOR, ROOT

from mwurl_cli.methods import Setting
from mwurl_cli.methods.kernels.q_learning import epsilon_at
from mwurl_cli.methods.q_learning import QHyper, QLearning, QLearningParams
from mwurl_cli.model.arrays import seed_state
from mwurl_cli.model.kernels import argmax_random_tie, uniform
from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import Rewards, build_mdp, evaluate_policy, optimal_values, uniform_policy


def make(text=CORRIDOR, max_steps=50, episodes=10, seed=0, **params):
    mdp = build_mdp(parse_maze(text), rewards=Rewards(step=-1, goal=0))
    return mdp, QLearning(
        mdp, QLearningParams(**params), Setting(1.0, max_steps, episodes), np.random.SeedSequence([seed, 0])
    )


def test_no_bootstrap_from_a_terminal_state():
    mdp, agent = make("SG\n", alpha=1.0, epsilon=0.0, q_init=10.0)
    steps = int(agent.run_episodes(0, 1)["steps"][0])
    tried = {int(a) for a in agent.trace[: steps - 1, 1]}  # the bumps taken before the move into the goal
    assert agent.trace[steps - 1, 1] == 1 and tried <= {0, 2, 3}
    q = agent.q[mdp.start]
    # The move into the goal: 0 + nothing, not 0 + 10. Each bump taken: -1 + 10 (the move right still at 10);
    # each bump not taken keeps its initial 10.
    assert q[1] == 0.0
    assert all(q[b] == (9.0 if b in tried else 10.0) for b in (0, 2, 3))


def test_every_bump_is_taken_in_some_seed():
    seen = set()
    for seed in range(20):
        mdp, agent = make("SG\n", seed=seed, alpha=1.0, epsilon=0.0, q_init=10.0)
        steps = int(agent.run_episodes(0, 1)["steps"][0])
        seen |= {int(a) for a in agent.trace[: steps - 1, 1]}
    assert seen == {0, 2, 3}  # so the test above checks the bootstrapping update of every bump somewhere


def test_truncation_is_not_termination():
    mdp, agent = make(max_steps=1, alpha=1.0, epsilon=0.0, q_init=5.0)
    out = agent.run_episodes(0, 1)
    assert out["steps"][0] == 1 and out["goal"][0] == 0
    # The one step still bootstraps from the non-terminal next state: -1 + 5.
    assert sorted(agent.q[mdp.start]) == [4.0, 5.0, 5.0, 5.0]


def test_ties_are_broken_uniformly_at_random():
    rng = seed_state(np.random.SeedSequence(1))
    picks = np.array(
        [argmax_random_tie(np.array([[0.0, 9.0, 0.0, 0.0], [1.0, 0.0, 1.0, 1.0]]), 1, rng) for _ in range(30000)]
    )
    counts = np.bincount(picks, minlength=4) / len(picks)
    np.testing.assert_allclose(counts, [1 / 3, 0, 1 / 3, 1 / 3], atol=0.015)
    assert argmax_random_tie(np.array([[0.0, 2.0, 1.0]]), 0, rng) == 1


def test_generator_is_uniform():
    rng = seed_state(np.random.SeedSequence(7))
    u = np.array([uniform(rng) for _ in range(50000)])
    assert 0.0 <= u.min() and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.005 and abs(u.var() - 1 / 12) < 0.002


def test_epsilon_decays_linearly():
    h = QHyper(alpha=0.1, gamma=1.0, eps0=1.0, eps1=0.1, decay=100, max_steps=10)
    assert epsilon_at(0, h) == 1.0
    assert epsilon_at(50, h) == pytest.approx(0.55)
    assert epsilon_at(500, h) == pytest.approx(0.1)


def test_same_seed_same_episodes_and_different_seed_differs():
    a = make(text="S....\n.....\n....G\n", seed=3, alpha=0.3)[1].run_episodes(0, 30)
    b = make(text="S....\n.....\n....G\n", seed=3, alpha=0.3)[1].run_episodes(0, 30)
    c = make(text="S....\n.....\n....G\n", seed=4, alpha=0.3)[1].run_episodes(0, 30)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(a["return"], c["return"])


def test_chunks_do_not_change_the_episodes():
    whole = make(text="S....\n.....\n....G\n", alpha=0.3)[1].run_episodes(0, 30)
    agent = make(text="S....\n.....\n....G\n", alpha=0.3)[1]
    parts = [agent.run_episodes(0, 10), agent.run_episodes(10, 20)]
    np.testing.assert_array_equal(np.concatenate([p["return"] for p in parts]), whole["return"])


def test_learns_the_quickstart_maze():
    mdp = build_mdp(load_maze(ROOT / "mazes" / "maze10.txt"), rewards=Rewards(step=-1, goal=0))
    optimal = optimal_values(mdp, 1.0, 200)[0][mdp.start]
    random_value = evaluate_policy(mdp, uniform_policy(mdp), 1.0, 200).value
    for seed in range(3):
        agent = QLearning(mdp, QLearningParams(alpha=0.5), Setting(1.0, 200, 300), np.random.SeedSequence([seed, 0]))
        agent.run_episodes(0, 300)
        learned = evaluate_policy(mdp, agent.policy(), 1.0, 200).value
        assert optimal - learned < 0.1 * (optimal - random_value)


SCRIPT = """
import json, numpy as np
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import Dynamics, build_mdp
from mwurl_cli.methods import Setting
from mwurl_cli.methods.q_learning import QLearning, QLearningParams
mdp = build_mdp(parse_maze("S..\\n.H.\\n..G\\n"), Dynamics(slip=0.2))
agent = QLearning(mdp, QLearningParams(alpha=0.4, epsilon=0.3), Setting(0.9, 30, 20), np.random.SeedSequence([5, 1]))
out = agent.run_episodes(0, 20)
print(json.dumps({k: v.tolist() for k, v in out.items()} | {"q": agent.q.tolist()}))
"""


@pytest.mark.slow
def test_kernel_runs_without_jit_and_gives_the_same_numbers():
    def run(disable: str) -> dict:
        env = {**os.environ, "NUMBA_DISABLE_JIT": disable}
        done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True)
        return json.loads(done.stdout)

    assert run("1") == run("0")
