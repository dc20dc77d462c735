"""Sweeps: points as configs of their own, rows equal to plain runs, tuning kept apart from testing, the study's
tables and figures, and a sweep's folder resumed and checked like a run's."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from commands import cli, names, refused
from conftest import ROOT, write

from mwurl_cli.config.sweep import load_study
from mwurl_cli.run.runner import Interrupted, RunOptions, resume_experiment, run_experiment
from mwurl_cli.run.task_loop import Pace

BASE = f"""\
name: study
mazes: [{ROOT}/mazes/open5.txt]
rewards: {{step: -1, goal: 0}}
episodes: 60
max_steps: 40
seeds: 2
eval_every: 20
methods:
  q-learning: {{alpha: 0.5, epsilon: 0.1}}
  grid-experts: {{}}
"""
GRID = (
    BASE
    + """\
sweep:
  params:
    methods.q-learning.alpha: [0.1, 0.5, 0.9]
    methods.q-learning.epsilon: [0.05, 0.1, 0.3]
"""
)
SELECT = GRID + "  select: {metric: auc, test_seeds: 3}\n"


def lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def one_folder(out: Path) -> Path:
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    return folder


@pytest.mark.slow
def test_a_3x3_grid_is_9_points_each_with_the_rows_of_a_plain_run_of_its_config(tmp_path):
    config = write(tmp_path / "grid.yaml", GRID)
    study = load_study(config)
    q_points = [p for p in study.points if p.methods == ("q-learning",)]
    assert len(q_points) == 9 and len(study.points) == 10  # and one for grid-experts, whose keys are not swept
    out = cli("run", config, "--out", tmp_path / "sweep")
    assert out.exit_code == 0, out.output
    folder = one_folder(tmp_path / "sweep")
    points = list(csv.DictReader(open(folder / "points.csv")))
    assert len(points) == 10 and points[0].keys() >= {"point", "methods.q-learning.alpha", "methods.q-learning.epsilon"}
    for p in (q_points[0], q_points[4], q_points[8], study.points[1]):
        sets = [f"--set={k}={v}" for k, v in p.values]
        plain_out = tmp_path / f"plain{p.id}"
        ran = cli("run", write(tmp_path / "base.yaml", BASE), "--out", plain_out, "-m", p.methods[0], *sets)
        assert ran.exit_code == 0, ran.output
        plain = one_folder(plain_out)
        for name in ("episodes.csv", "evals.csv", "policies.csv"):
            swept = lines(folder / name)
            assert swept[0] == "point," + lines(plain / name)[0]
            mine = [line.partition(",")[2] for line in swept[1:] if line.startswith(f"{p.id},")]
            assert mine == lines(plain / name)[1:], (p.id, name)


def test_model_keys_cross_with_every_method_and_method_keys_only_with_their_own(tmp_path):
    text = BASE + "sweep:\n  params:\n    dynamics.slip: [0.0, 0.2]\n    methods.q-learning.alpha: [0.2, 0.8]\n"
    study = load_study(write(tmp_path / "s.yaml", text))
    runs = sorted((p.methods, tuple(p.values)) for p in study.points)
    assert len(study.points) == 2 * 2 + 2  # q-learning's 2 x 2, grid-experts once per slip
    assert (("grid-experts",), (("dynamics.slip", 0.2),)) in runs
    assert all(p.config.dynamics.slip == dict(p.values)["dynamics.slip"] for p in study.points)


def test_a_random_sweep_is_the_same_with_its_seed_and_differs_with_another(tmp_path):
    block = "sweep:\n  method: random\n  samples: 6\n  seed: {seed}\n  params:\n"
    block += "    methods.q-learning.alpha: {{min: 0.01, max: 1.0, log: true}}\n"
    block += "    methods.q-learning.epsilon: [0.05, 0.1, 0.2]\n    max_steps: {{min: 20, max: 60, int: true}}\n"
    first, again, other = (
        [p.values for p in load_study(write(tmp_path / f"r{i}.yaml", BASE + block.format(seed=s))).points]
        for i, s in enumerate((7, 7, 8))
    )
    assert first == again and first != other
    alphas = [dict(v)["methods.q-learning.alpha"] for v in first if "methods.q-learning.alpha" in dict(v)]
    assert len(alphas) == 6 and all(0.01 <= a <= 1.0 for a in alphas)
    assert all(isinstance(dict(v)["max_steps"], int) for v in first)


@pytest.fixture(scope="module")
def selected(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("selected")
    out = cli("run", write(base / "select.yaml", SELECT), "--out", base / "out", "--jobs", "2")
    assert out.exit_code == 0, out.output
    assert "selected: open5, q-learning: point" in out.output
    return one_folder(base / "out")


@pytest.mark.slow
def test_test_seeds_never_overlap_tuning_seeds_and_the_winner_is_best_on_the_tuning_metric(selected, tmp_path):
    compared = cli("compare", selected)
    assert compared.exit_code == 0, compared.output
    rows = list(csv.DictReader(open(selected / "sweep.csv")))
    points = {r["point"]: r for r in csv.DictReader(open(selected / "points.csv"))}
    evals = list(csv.DictReader(open(selected / "evals.csv")))
    tune_seeds = {e["seed"] for e in evals if points[e["point"]]["phase"] == "tune"}
    test_seeds = {e["seed"] for e in evals if points[e["point"]]["phase"] == "test"}
    assert tune_seeds == {"0", "1"} and test_seeds == {"2", "3", "4"}
    manifest = json.loads((selected / "manifest.json").read_text())
    for choice in manifest["selection"]:
        tune = [r for r in rows if r["phase"] == "tune" and r["method"] == choice["method"]]
        best = max(tune, key=lambda r: (float(r["auc"]), -int(r["point"])))
        assert int(best["point"]) == choice["point"]
        test = [r for r in rows if r["phase"] == "test" and r["method"] == choice["method"]]
        assert len(test) == 1 and int(test[0]["of"]) == choice["point"] and test[0]["seeds"] == "3"
    summary = list(csv.DictReader(open(selected / "summary.csv")))
    assert {r["method"] for r in summary} == {"q-learning", "grid-experts"}
    assert all(r["seeds"] == "3" for r in summary)  # the final comparison: the test runs alone
    assert all(float(r["steps_per_second"]) > 0 and float(r["wall_seconds"]) > 0 for r in summary)  # the journal's
    checked = cli("check", selected)
    assert checked.exit_code == 0, checked.output


def test_overlapping_test_seeds_are_refused(tmp_path):
    text = GRID + "  select: {metric: final, test_seeds: [1, 5]}\n"
    assert names(refused(cli("check", write(tmp_path / "s.yaml", text))), "test seeds [1]", "must be others")


@pytest.mark.slow
def test_the_figures_plot_what_sweep_csv_holds(selected):
    from matplotlib.figure import Figure

    from mwurl_cli.analysis.study import heatmaps, seed_measures, sensitivity, sweep_rows
    from mwurl_cli.figures.sweep import plot_heatmap, plot_sensitivity
    from mwurl_cli.folder.results import load_run

    cli("compare", selected)
    run = load_run(selected)
    measures = seed_measures(run)
    table = sweep_rows(run, measures)
    rows = [r for r in csv.DictReader(open(selected / "sweep.csv")) if r["phase"] == "tune"]
    q = [r for r in rows if r["method"] == "q-learning"]
    (alpha,) = [p for p in sensitivity(run, table, measures) if p.name == "alpha"]
    ax = plot_sensitivity(alpha, ax=Figure().subplots())
    asymptotic, interim = ax.lines[0].get_ydata(), ax.lines[1].get_ydata()
    for i, a in enumerate(sorted({float(r["methods.q-learning.alpha"]) for r in q})):
        at = [r for r in q if float(r["methods.q-learning.alpha"]) == a]  # a marginal over epsilon: equal seeds
        assert asymptotic[i] == pytest.approx(np.mean([float(r["value"]) for r in at]))
        assert interim[i] == pytest.approx(np.mean([float(r["interim"]) for r in at]))
    (heat,) = heatmaps(run, table)
    ax, _ = plot_heatmap(heat, ax=Figure().subplots())
    shown = ax.images[0].get_array()
    for r in q:
        x = heat.x.index(float(r["methods.q-learning.alpha"]))
        y = heat.y.index(float(r["methods.q-learning.epsilon"]))
        assert shown[y, x] == pytest.approx(float(r["value"]))
    plots = {p.name for p in (selected / "plots").iterdir()}
    assert {"open5-sweep-alpha.png", "open5-sweep-epsilon.png", "open5-q-learning-heatmap.png"} <= plots


@pytest.mark.slow
def test_jobs_and_interruptions_change_no_row(selected, tmp_path, monkeypatch):
    study = load_study(write(tmp_path / "select.yaml", SELECT))
    one = run_experiment(study, tmp_path / "one", RunOptions(jobs=1)).run_dir
    names = ("episodes.csv", "evals.csv", "policies.csv", "points.csv", "config.yaml")
    for name in names:
        assert (one / name).read_bytes() == (selected / name).read_bytes(), name
    for stop_at, period in ((500, None), (500, 0.0), (1250, 0.0)):  # in tuning (default period, every chunk), in test
        pace = Pace() if period is None else Pace(checkpoint_seconds=period)
        seen = [0]

        def stop_after(task, kind, n, limit=stop_at, seen=seen):
            seen[0] += n
            if seen[0] > limit:
                raise KeyboardInterrupt

        with pytest.raises(Interrupted) as e:
            run_experiment(
                study, tmp_path / f"cut{stop_at}{period}", RunOptions(jobs=1, progress=stop_after, pace=pace)
            )
        checked = cli("check", e.value.run_dir)
        assert checked.exit_code == 1 and "resume with" in checked.output, checked.output
        resume_experiment(e.value.run_dir, RunOptions(jobs=1))
        for name in names:
            assert (e.value.run_dir / name).read_bytes() == (selected / name).read_bytes(), (stop_at, period, name)


@pytest.mark.parametrize(
    "block, words",
    [
        ("sweep:\n  params: {methods.sarsa.alpha: [0.1]}\n", ("sarsa is not a method of this config",)),
        ("sweep:\n  params: {gamma: {min: 0.5, max: 1}}\n", ("a range {min, max} needs method: random",)),
        ("sweep:\n  method: random\n  params: {gamma: [0.9]}\n", ("needs samples",)),
        ("sweep:\n  params: {gamma: []}\n", ("lists no values",)),
        ("sweep:\n  wat: 1\n  params: {gamma: [0.9]}\n", ("unknown key sweep.wat",)),
        (
            "sweep:\n  params: {methods.q-learning.alpha: [0.5, -1]}\n",
            ("sweep point 1", "alpha=-1", "methods.q-learning.alpha"),
        ),
        ("sweep:\n  params: {gamma: [0.9]}\n  select: {metric: best}\n", ("metric must be one of auc, final",)),
    ],
)
def test_bad_sweeps_get_one_line_naming_the_point_or_key(tmp_path, block, words):
    assert names(refused(cli("check", write(tmp_path / "s.yaml", BASE + block))), *words)


def test_the_sweep_option_crosses_its_keys_from_the_command_line(tmp_path):
    config = write(tmp_path / "base.yaml", BASE)
    out = cli(
        "check", config, "--sweep", "methods.q-learning.alpha=0.1,0.5", "--sweep", "methods.q-learning.epsilon=0.1,0.2"
    )
    assert out.exit_code == 0 and "a sweep of 5 points" in out.output, out.output
    refused(cli("check", config, "--sweep", "methods.q-learning.alpha"), "expected KEY=V1,V2")


def test_a_duplicated_row_in_a_sweeps_folder_is_named(selected, tmp_path):
    import shutil

    copy = Path(shutil.copytree(selected, tmp_path / "copy"))
    text = lines(copy / "episodes.csv")
    (copy / "episodes.csv").write_text("\n".join([*text[:5], text[4], *text[5:]]) + "\n")
    assert names(refused(cli("check", copy)), "episodes.csv:6", "point 0/q-learning/open5/seed 0")


@pytest.mark.slow
def test_points_of_different_models_are_different_problems_in_the_comparison(tmp_path):
    text = BASE + "sweep:\n  params:\n    dynamics.slip: [0.0, 0.3]\n    methods.q-learning.alpha: [0.2, 0.8]\n"
    text += "  select: {metric: final, test_seeds: 2}\n"
    out = cli("run", write(tmp_path / "s.yaml", text), "--out", tmp_path / "out")
    assert out.exit_code == 0, out.output
    folder = one_folder(tmp_path / "out")
    summary = list(csv.DictReader(open(folder / "summary.csv")))
    problems = {r["maze"] for r in summary}
    assert problems == {"open5 [dynamics.slip=0.0]", "open5 [dynamics.slip=0.3]"}
    for maze in problems:
        assert {r["method"] for r in summary if r["maze"] == maze} == {"q-learning", "grid-experts"}
    sweep = list(csv.DictReader(open(folder / "sweep.csv")))
    optimum = {r["dynamics.slip"]: float(r["optimal"]) for r in sweep}
    assert optimum["0.0"] == -7 and optimum["0.3"] < -7  # each model its own optimum
