"""§4.3 reward-strategy experts: the loss rule, the deadlock and its break, strategies by hand, oracle, replay."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from conftest import ROOT, write
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mwurl_cli.config.load import load_config
from mwurl_cli.errors import MwurlError
from mwurl_cli.methods import Setting
from mwurl_cli.methods.feedback import RoundInfo, parse_rating, read_ratings
from mwurl_cli.methods.reward_experts import FEEDBACK, RewardExperts, RewardExpertsParams, strategy_losses
from mwurl_cli.methods.reward_strategies import goal_distances, strategy_rewards
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp
from mwurl_cli.run.runner import RunOptions, run_experiment

UP, RIGHT, DOWN, LEFT = range(4)


def test_loss_rule_below_above_and_at_the_average():
    p = np.array([0.2, 0.5, 0.3])
    np.testing.assert_array_equal(strategy_losses(p, 0.6), [0.6, -0.6, 0.6])
    np.testing.assert_array_equal(strategy_losses(p, -0.4), [-0.4, 0.4, -0.4])
    np.testing.assert_array_equal(strategy_losses(np.array([0.25, 0.25, 0.5]), 1.0)[:2], [1.0, 1.0])
    np.testing.assert_array_equal(strategy_losses(np.full(4, 0.25), 1.0), 0.0)  # at 1/K: loss 0


class Always:
    def __init__(self, h):
        self.h, self.seen = h, []

    def rate(self, info: RoundInfo):
        self.seen.append(info.round)
        return self.h


def make(perturbation=1e-3, source=None, **params):
    mdp = build_mdp(parse_maze("S...\n....\n...G\n"), rewards=Rewards(step=-1, goal=0))
    params = RewardExpertsParams(perturbation=perturbation, feedback_every=5, **params)
    return RewardExperts(mdp, params, Setting(1.0, 50, 100), np.random.SeedSequence([0, 0]), rater=source)


def test_equal_weights_deadlock_and_the_perturbation_breaks_it():
    stuck = make(perturbation=0.0, source=Always(1.0))
    stuck.run_episodes(0, 50)
    np.testing.assert_array_equal(stuck.logw, 0.0)  # every weight is exactly 1/K: every loss is 0, forever
    moving = make(source=Always(1.0))
    start = moving.logw.copy()
    assert 0 < np.abs(start).max() <= 1e-3
    moving.run_episodes(0, 50)
    assert np.abs(moving.logw - start).max() > 0.1
    assert moving.feedback.seen == list(range(1, 11))


def test_rounds_do_not_depend_on_chunking():
    a, b = make(source=Always(0.5)), make(source=Always(0.5))
    ra = a.run_episodes(0, 30)
    rb = [b.run_episodes(0, 7), b.run_episodes(7, 16), b.run_episodes(23, 7)]
    np.testing.assert_array_equal(ra["return"], np.concatenate([r["return"] for r in rb]))
    np.testing.assert_array_equal(a.logw, b.logw)


def test_combination_normalized_and_raw():
    agent = make(strategies=(("task", 1.0), ("energy", 2.0)), init_weights=(1.0, 3.0), perturbation=0.0)
    np.testing.assert_allclose(agent.combined_reward(), 0.25 * agent.R[0] + 0.75 * agent.R[1])
    raw = make(strategies=(("task", 1.0), ("energy", 2.0)), init_weights=(1.0, 3.0), perturbation=0.0, combine="raw")
    np.testing.assert_allclose(raw.combined_reward(), raw.R[0] + 3.0 * raw.R[1])
    np.testing.assert_array_equal(raw.R[1][~raw.mdp.terminal], -2.0)


def test_strategies_by_hand():
    mdp = build_mdp(parse_maze(".....\nS.H.G\n.....\n"), Dynamics(), Rewards(step=-1, goal=0, hole=-5))
    at = lambda r, c: mdp.state_of_cell[r, c]  # noqa: E731
    d = goal_distances(mdp)
    assert d[at(1, 0)] == 6 and d[at(1, 1)] == 5 and d[at(1, 3)] == 1 and d[at(1, 2)] == np.inf  # around the hole
    progress = strategy_rewards(mdp, "progress")
    assert progress[at(0, 3), RIGHT, 0] == 1 and progress[at(0, 3), LEFT, 0] == -1 and progress[at(0, 3), UP, 0] == 0
    safety = strategy_rewards(mdp, "safety")
    assert safety[at(1, 0), UP, 0] == 0 and safety[at(1, 1), RIGHT, 0] == -1 and safety[at(0, 1), RIGHT, 0] == -1
    bump = strategy_rewards(mdp, "bump")
    assert bump[at(1, 0), LEFT, 0] == -1 and bump[at(1, 0), RIGHT, 0] == 0
    np.testing.assert_array_equal(strategy_rewards(mdp, "task"), mdp.reward)
    np.testing.assert_array_equal(strategy_rewards(mdp, "energy")[at(1, 0)], -1.0)
    assert (strategy_rewards(mdp, "energy")[mdp.terminal] == 0).all()


@pytest.mark.slow
def test_oracle_moves_weight_to_the_maze_s_own_reward(tmp_path):
    """configs/reward-experts.yaml, as its comment promises over its seeds: the oracle's ratings move the weight to
    `task` (against a strategy paying +1 per step) in every seed."""
    cfg = load_config(ROOT / "configs" / "reward-experts.yaml")
    run_dir = run_experiment(cfg, tmp_path, RunOptions(jobs=2)).run_dir
    rows = list(csv.DictReader(open(run_dir / "feedback.csv")))
    last = max(int(r["round"]) for r in rows)
    final = [float(r["weight_after"]) for r in rows if r["strategy"] == "task" and int(r["round"]) == last]
    assert len(final) == 5 and all(w > 0.999 for w in final), final


def test_replay_reproduces_an_oracle_run(tmp_path):
    short = ["seeds=2", "episodes=300", "eval_every=50", "methods.reward-experts.feedback_every=50"]
    cfg = load_config(ROOT / "configs" / "reward-experts.yaml", short)
    first = run_experiment(cfg, tmp_path / "a", RunOptions(jobs=1)).run_dir
    replay = load_config(
        ROOT / "configs" / "reward-experts.yaml",
        [
            *short,
            "methods.reward-experts.feedback=replay",
            f"methods.reward-experts.replay_file={first / 'feedback.csv'}",
        ],
    )
    second = run_experiment(replay, tmp_path / "b", RunOptions(jobs=1)).run_dir
    for name in ("episodes.csv", "evals.csv", "feedback.csv"):
        assert sorted(open(first / name)) == sorted(open(second / name))


def test_replay_files(tmp_path):
    plain = write(tmp_path / "r.txt", "0.5\n s \n-1\n")
    assert read_ratings(plain, "m", 0) == [0.5, None, -1.0]
    with pytest.raises(MwurlError, match=r"bad.txt:2: '2' is not in \[-1, 1\]"):
        read_ratings(write(tmp_path / "bad.txt", "0.5\n2\n"), "m", 0)
    with pytest.raises(MwurlError, match="no such replay file"):
        read_ratings(tmp_path / "none.txt", "m", 0)
    short = make(feedback="replay", replay_file=str(plain))
    with pytest.raises(MwurlError, match="holds 3 ratings, but the run asks for round 4"):
        short.run_episodes(0, 20)
    for text, value in (("0.5", 0.5), (" -1 ", -1.0), ("+.3", 0.3), ("1.", 1.0), ("s", None)):
        assert parse_rating(text) == value
    for text in ("abc", "2", "-1.5", "nan", "inf"):
        with pytest.raises(ValueError):
            parse_rating(text)


@settings(max_examples=20, deadline=None)
@given(
    st.floats(0.01, 0.99),
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=1, max_size=40),
    st.sampled_from(["linear", "exp"]),
)
@example(0.75, [-1.0, 1.0, 1.0, 1.0], "linear")  # a weight rounds to 1.0 (see the last assert)
def test_long_runs_keep_weights_finite_and_losses_in_range(eta, ratings, rule):
    class Scripted:
        def rate(self, info):
            return ratings[(info.round - 1) % len(ratings)]

    agent = make(source=Scripted(), eta=eta, update=rule, strategies=(("task", 1.0), ("progress", 1.0), ("bump", 2.0)))
    agent.run_episodes(0, 200)
    rows = FEEDBACK.named(agent.drain_logs()["feedback.csv"])
    assert np.isfinite(agent.logw).all() and len(rows) == 3 * 40
    # A weight never reaches 0; one strategy's can round to exactly 1.0 once the others' are below 1e-16 of it
    # (eta 0.75, ratings -1, 1, 1, 1: the others' weights are e^-43 of progress's after 35 rounds).
    assert all(abs(r["loss"]) <= 1 and 0 < r["weight_before"] <= 1 and 0 < r["weight_after"] <= 1 for r in rows)
    np.testing.assert_allclose(sum(r["weight_after"] for r in rows[-3:]), 1.0)
