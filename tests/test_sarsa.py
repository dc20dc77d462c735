"""Sarsa and Expected Sarsa: the update replayed by hand from each episode's trace, and the book's cliff walk."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.methods import Setting
from mwurl_cli.methods.sarsa import ExpectedSarsa, Sarsa, SarsaParams
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp

ROOM = "S...\n.H..\n...G\n"


def make(cls, seed=0, **params):
    mdp = build_mdp(parse_maze(ROOM), Dynamics(slip=0.2), Rewards(step=-1, goal=0, hole=-10))
    return cls(mdp, SarsaParams(**params), Setting(0.9, 500, 40), np.random.SeedSequence([seed, 0]))


def expectation(q_row, eps):
    """sum_a pi(a) q(a) for the epsilon-greedy pi with ties split, written out."""
    best = np.flatnonzero(q_row == q_row.max())
    pi = np.full(len(q_row), eps / len(q_row))
    pi[best] += (1 - eps) / len(best)
    return float(pi @ q_row)


@pytest.mark.parametrize("cls", [Sarsa, ExpectedSarsa])
def test_each_update_replayed_from_the_trace(cls):
    agent = make(cls, alpha=0.3, epsilon=0.2, q_init=1.0)
    mdp, q = agent.mdp, agent.q.copy()
    for e in range(40):
        steps = int(agent.run_episodes(e, 1)["steps"][0])
        assert steps < 500  # every episode ended at the goal or a hole, so the trace holds every update
        trace = agent.trace[:steps]
        for t, (s, a, j) in enumerate(trace):
            s2 = mdp.next_state[s, a, j]
            target = mdp.reward[s, a, j]
            if not mdp.terminal[s2]:
                target += 0.9 * (expectation(q[s2], 0.2) if agent.expected else q[s2, trace[t + 1, 1]])
            q[s, a] += 0.3 * (target - q[s, a])
        np.testing.assert_allclose(agent.q, q, rtol=0, atol=1e-12)
    assert (agent.q != 1.0).sum() > 10  # many entries were updated, not just a few


def test_expected_sarsa_with_no_exploration_is_q_learning_s_target():
    agent = make(ExpectedSarsa, alpha=0.5, epsilon=0.0)
    agent.q[:] = np.arange(agent.q.size).reshape(agent.q.shape) % 3  # ties in many rows
    q = agent.q.copy()
    agent.run_episodes(0, 1)
    s, a, j = agent.trace[0]
    s2 = agent.mdp.next_state[s, a, j]
    assert agent.q[s, a] == pytest.approx(q[s, a] + 0.5 * (agent.mdp.reward[s, a, j] + 0.9 * q[s2].max() - q[s, a]))


@pytest.mark.slow
def test_the_cliff_walk_through_the_cli_keeps_the_book_s_ordering(tmp_path):
    """configs/cliff.yaml as a user runs it: online returns as in Sutton & Barto's Figure 6.4 (Sarsa about -25,
    Q-learning about -50), and the exact values of the learned greedy policies: Q-learning's is the optimal edge
    path (-13), the on-policy methods' a safer, longer one."""
    result = CliRunner().invoke(app, ["run", str(ROOT / "configs" / "cliff.yaml"), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    (run_dir,) = list(tmp_path.iterdir())
    ep = read_csv(run_dir / "episodes.csv")
    online = {}
    for method in ("q-learning", "sarsa", "expected-sarsa"):
        sel = (ep["method"] == method) & (ep["episode"] >= 100)
        online[method] = float(ep["return"][sel].mean())
    assert -65 < online["q-learning"] < -40 and -35 < online["sarsa"] < -18, online
    assert online["q-learning"] < online["sarsa"] - 10 and online["q-learning"] < online["expected-sarsa"] - 10
    ev = read_csv(run_dir / "evals.csv")
    last = ev["episode"] == 500
    value = {m: ev["value"][last & (ev["method"] == m)] for m in online}
    assert (value["q-learning"] == -13).all() and (value["sarsa"] < -13).all(), value
