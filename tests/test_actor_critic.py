"""§2.4 actor-critic: learning with either critic, the softmax actor, and reproducibility."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from mwurl_cli.methods import Setting
from mwurl_cli.methods.actor_critic import ActorCritic, ActorCriticParams
from mwurl_cli.model.maze import load_maze
from mwurl_cli.model.mdp import Rewards, build_mdp, evaluate_policy, optimal_values, uniform_policy

MDP = build_mdp(load_maze(ROOT / "mazes" / "dyna-maze.txt"), rewards=Rewards(step=-1, goal=0))


@pytest.mark.parametrize("critic", ["v", "q"])
def test_learns_the_dyna_maze(critic):
    """From the uniform policy's exact value (-190.2 in 200 steps) to within 10% of the gap from optimal (-13)."""
    lo = evaluate_policy(MDP, uniform_policy(MDP), 1.0, 200).value
    best = optimal_values(MDP, 1.0, 200)[0][MDP.start]
    for seed in range(2):
        agent = ActorCritic(
            MDP, ActorCriticParams(critic=critic), Setting(1.0, 200, 400), np.random.SeedSequence([seed, 0])
        )
        agent.run_episodes(0, 400)
        value = evaluate_policy(MDP, agent.policy(), 1.0, 200).value
        assert best - value < 0.1 * (best - lo), (critic, value)
        np.testing.assert_allclose(agent.policy().sum(axis=1), 1.0)


def test_same_seed_same_episodes():
    runs = [
        ActorCritic(MDP, ActorCriticParams(), Setting(0.95, 100, 20), np.random.SeedSequence([1, 0])).run_episodes(
            0, 20
        )
        for _ in range(2)
    ]
    for key in runs[0]:
        np.testing.assert_array_equal(runs[0][key], runs[1][key])
