"""The bundled configs keep the promises their comments make, over all their seeds."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from mwurl_cli.config.load import load_config
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.run.runner import RunOptions, run_experiment


@pytest.mark.slow
def test_windy_q_learning_finds_the_optimum_in_every_seed_and_returns_about_17(tmp_path):
    run_dir = run_experiment(load_config(ROOT / "configs" / "windy.yaml"), tmp_path, RunOptions(jobs=2)).run_dir
    evals = read_csv(run_dir / "evals.csv")
    mine = (evals["method"] == "q-learning") & (evals["episode"] == 300)
    assert mine.sum() == 5 and np.all(evals["gap"][mine] == 0.0) and np.all(evals["optimal"][mine] == -15.0)
    episodes = read_csv(run_dir / "episodes.csv")
    late = (episodes["method"] == "q-learning") & (episodes["episode"] >= 270)
    assert -18.5 < episodes["return"][late].mean() < -16.5  # the epsilon-greedy policy of Q* takes 17.05 steps


@pytest.mark.slow
def test_frozenlake_q_learning_reaches_the_goal_in_every_seed(tmp_path):
    run_dir = run_experiment(load_config(ROOT / "configs" / "q-learning.yaml"), tmp_path, RunOptions(jobs=2)).run_dir
    evals = read_csv(run_dir / "evals.csv")
    last = evals["episode"] == 30000
    assert last.sum() == 4 and np.all(evals["success"][last] > 0.75)
