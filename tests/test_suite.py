"""Suites across mazes: rliable's definitions on hand-worked cases (a stratified resample stays within its maze, a
median over mazes of per-maze means), exact normalized scores (the optimum 1, the uniform policy 0), and a suite
through the CLI: the aggregates first, per-maze figures only when asked."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from commands import cli, names, refused
from conftest import write

from mwurl_cli.analysis.suite import mean_improvement, scores, statistic, stratified
from mwurl_cli.model.families import Family, generate
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import (
    Dynamics,
    Rewards,
    build_mdp,
    evaluate_policy,
    greedy_policy,
    optimal_values,
    uniform_policy,
)

#: 3 runs (rows) x 2 mazes (columns).
X = np.array([[0.0, 1.0], [0.5, 0.2], [1.0, 0.4]])


def test_the_metrics_are_rliables_on_a_hand_worked_case():
    # per-maze means 0.5 and 0.5333...; every run together sorted: 0, 0.2, 0.4, 0.5, 1, 1
    assert statistic("Mean", X) == pytest.approx((0.5 + 1.6 / 3) / 2, abs=1e-15)
    assert statistic("IQM", X) == pytest.approx((0.2 + 0.4 + 0.5 + 1.0) / 4, abs=1e-15)  # one cut at each end
    assert statistic("Optimality gap", X) == pytest.approx(1 - 3.1 / 6, abs=1e-15)
    three = np.array([[0.0, 1.0, 0.9], [0.0, 1.0, 0.7]])  # per-maze means 0, 1, 0.8: the median is 0.8
    assert statistic("Median", three) == pytest.approx(0.8, abs=1e-15) and statistic("Mean", three) == pytest.approx(
        0.6
    )
    assert statistic("Optimality gap", np.array([[1.5, 0.5]])) == pytest.approx(0.25)  # scores above 1 count as 1


def test_a_stratified_resample_draws_runs_within_each_maze_only():
    x = np.array([[1.0, 10.0, 100.0], [2.0, 20.0, 200.0], [3.0, 30.0, 300.0], [4.0, 40.0, 400.0]])
    rng = np.random.Generator(np.random.PCG64(5))
    resampled = stratified(x, rng, 50)
    assert resampled.shape == (50, 4, 3)
    for j in range(3):
        assert set(resampled[:, :, j].ravel()) <= set(x[:, j])
    rng = np.random.Generator(np.random.PCG64(5))
    idx = rng.integers(0, 4, size=(50, 4, 3))  # the same draws, taken one by one
    assert all(resampled[b, i, j] == x[idx[b, i, j], j] for b in range(50) for i in range(4) for j in range(3))


def test_the_probability_of_improvement_is_averaged_over_mazes():
    x, y = np.array([[1.0, 0.0], [2.0, 0.0]]), np.array([[0.0, 0.0], [3.0, 1.0]])
    # maze 0: pairs (1>0, 1<3, 2>0, 2<3) = 2/4; maze 1: (0=0: 1/2, 0<1, 0=0: 1/2, 0<1) = 1/4
    assert mean_improvement(x, y) == pytest.approx((0.5 + 0.25) / 2)


@pytest.mark.parametrize("family", [Family("perfect", 9, 9, count=4), Family("rooms", 11, 11, count=3, rooms=3)])
def test_the_optimum_scores_1_and_the_uniform_policy_0_on_every_maze(family):
    for name, text in generate(family, "test"):
        mdp = build_mdp(parse_maze(text, name), Dynamics(slip=0.1), Rewards())
        v, q = optimal_values(mdp, 0.99, 200)
        best = evaluate_policy(mdp, greedy_policy(q), 0.99, 200).value
        uniform = evaluate_policy(mdp, uniform_policy(mdp), 0.99, 200).value
        optimal = float(v[mdp.start_states[0]])
        assert abs(scores(np.array(best), np.array(optimal), uniform) - 1) <= 1e-12
        assert abs(scores(np.array(uniform), np.array(optimal), uniform)) <= 1e-12


SUITE = """\
name: suite
mazes: [{family: perfect, size: 7x7, count: 3, seed: 1}]
episodes: 40
max_steps: 60
gamma: 0.99
seeds: 2
methods:
  q-learning: {alpha: 0.5}
  actor-critic: {}
"""


@pytest.mark.slow
def test_a_suite_is_compared_across_its_mazes_and_each_maze_only_when_asked(tmp_path):
    config = write(tmp_path / "suite.yaml", SUITE)
    result = cli("compare", config, "--out", tmp_path / "r", "--quiet", "--jobs", "1")
    assert result.exit_code == 0, result.output
    assert "across the suite: 3 mazes x 2 seeds" in result.output and "per maze: 6 rows in summary.csv" in result.output
    (folder,) = (tmp_path / "r").iterdir()
    assert sorted(p.name for p in (folder / "plots").glob("*.png")) == ["suite-aggregates.png", "suite-reliability.png"]
    with open(folder / "aggregates.csv") as f:
        rows = list(csv.DictReader(f))
    metrics = [r["metric"] for r in rows]
    assert metrics.count("IQM") == metrics.count("Optimality gap") == 2 and len(rows) == 2 * 4 + 1  # + P(best >)
    with open(folder / "scores.csv") as f:
        scored = list(csv.DictReader(f))
    assert len(scored) == 3 * 2 * 2 * len({r["episode"] for r in scored})
    # both start from the uniform random policy (Q and preferences at 0): every score at episode 0 is 0
    assert all(abs(float(r["score"])) <= 1e-12 for r in scored if r["episode"] == "0")
    report = cli("report", folder, "--out", tmp_path / "suite.html")
    page = (tmp_path / "suite.html").read_text()
    assert report.exit_code == 0 and "<h2>Across the suite: 3 mazes x 2 seeds</h2>" in page, report.output
    assert page.count("<figcaption>Across the suite") == 2 and page.count("<img") == 2  # the suite's two, once
    per_maze = cli("plot", folder, "--per-maze")
    assert per_maze.exit_code == 0, per_maze.output
    assert (folder / "plots" / "perfect-7x7-s1-0-learning.png").is_file()
    shown = cli("compare", folder, "--per-maze", "--no-plots", "--quiet")
    assert shown.exit_code == 0 and "perfect-7x7-s1-2" in shown.output
    listed = cli("ls", tmp_path / "r", "--format", "json")
    assert json.loads(listed.stdout)[0]["mazes"] == "perfect-7x7-s1-0 perfect-7x7-s1-1 perfect-7x7-s1-2", listed.output


def test_a_suite_run_ends_with_the_aggregates_across_its_mazes_not_a_row_per_maze(tmp_path):
    config = write(tmp_path / "suite.yaml", SUITE)
    result = cli("run", config, "--out", tmp_path / "r", "--quiet", "--jobs", "1")
    assert result.exit_code == 0, result.output
    table = result.output[result.output.index("across the suite: 3 mazes x 2 seeds") :]
    assert "per maze: 6 rows in summary.csv" in table and "perfect-7x7-s1-0" not in table, table


def test_a_suite_maze_without_a_normalized_score_is_one_line(tmp_path):
    config = write(tmp_path / "flat.yaml", "mazes: [{family: perfect, size: 5x5}]\nrewards: {step: 0, goal: 0}\n"
                   "gamma: 0.9\nmethods: {q-learning: {}}\n")  # fmt: skip
    assert names(refused(cli("check", config)), "perfect-5x5-s0-0", "equals the uniform random policy's")


def test_on_every_maze_of_the_bundled_suite_the_optimum_scores_1_and_the_uniform_policy_0():
    from conftest import ROOT

    from mwurl_cli.config.load import load_config
    from mwurl_cli.config.plan import prepare_mdp

    config = load_config(ROOT / "configs" / "suites" / "perfect-11x11.yaml")
    assert config.suite and len(config.mazes) == 50
    for path in config.mazes:
        mdp = prepare_mdp(config, path)
        v, q = optimal_values(mdp, config.gamma, config.max_steps)
        best = evaluate_policy(mdp, greedy_policy(q), config.gamma, config.max_steps).value
        uniform = evaluate_policy(mdp, uniform_policy(mdp), config.gamma, config.max_steps).value
        optimal = float(v[mdp.start_states[0]])
        assert abs(scores(np.array(best), np.array(optimal), uniform) - 1) <= 1e-12, path.stem
        assert abs(scores(np.array(uniform), np.array(optimal), uniform)) <= 1e-12, path.stem
