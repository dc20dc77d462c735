"""`mwurl compare`: the summary equals a recomputation, plots show the CSV means, folders are never changed."""

from __future__ import annotations

import csv
import hashlib
import subprocess
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, mwurl_command, write
from folders import rewrite_journal
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.figure import Figure
from typer.testing import CliRunner

from mwurl_cli.analysis.comparable import collect
from mwurl_cli.analysis.compare import compare_runs
from mwurl_cli.analysis.figure_data import figure_data
from mwurl_cli.cli import app
from mwurl_cli.config.load import load_config
from mwurl_cli.figures.learning import plot_returns, plot_value
from mwurl_cli.folder.results import load_run
from mwurl_cli.methods import column_kinds
from mwurl_cli.run.runner import RunOptions, run_experiment

CONFIG = f"""\
name: cmp
mazes: [{ROOT}/mazes/open5.txt, {ROOT}/mazes/tiny.txt]
rewards: {{step: -1, goal: 0, hole: -10}}
episodes: 60
max_steps: 40
seeds: 3
eval_every: 20
methods:
  q-learning: {{alpha: 0.5}}
  policy-experts: {{update: exp, signal: q-star}}
  reward-experts: {{feedback_every: 10}}
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("cmp")
    return run_experiment(load_config(write(base / "c.yaml", CONFIG)), base / "results", RunOptions(jobs=1)).run_dir


def table(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(open(path)))


def digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.glob("*.csv") if p.name != "summary.csv"}


def test_summary_equals_a_recomputation_from_the_csvs(run_dir):
    result = compare_runs([run_dir], run_dir, figures=False)
    episodes, evals = table(run_dir / "episodes.csv"), table(run_dir / "evals.csv")
    returns, last, first = defaultdict(lambda: defaultdict(list)), defaultdict(dict), defaultdict(dict)
    for r in episodes:
        returns[(r["maze"], r["method"])][r["seed"]].append((int(r["episode"]), float(r["return"])))
    for r in evals:
        key, seed, ep = (r["maze"], r["method"]), r["seed"], int(r["episode"])
        if ep == 60:
            last[key][seed] = r
        if ep == 0:
            first[key][seed] = r
    rows = table(result.summary)
    assert len(rows) == 6
    for row in rows:
        key = (row["maze"], row["method"])
        finals = [np.mean([v for e, v in sorted(eps) if e >= 54]) for eps in returns[key].values()]
        assert float(row["final_return"]) == pytest.approx(np.mean(finals), abs=1e-12)
        for column in ("value", "gap", "success", "optimal"):
            assert float(row[column]) == pytest.approx(
                np.mean([float(r[column]) for r in last[key].values()]), abs=1e-12
            )
        first_gap = np.mean([float(r["gap"]) for r in first[key].values()])
        assert float(row["gap_vs_first"]) == pytest.approx(float(row["gap"]) / first_gap, abs=1e-12)
        assert float(row["final_return_lo"]) <= float(row["final_return"]) <= float(row["final_return_hi"])
        assert row["seeds"] == "3"
    for maze in ("open5", "tiny"):
        group = [r for r in rows if r["maze"] == maze]
        top = max(float(r["value"]) for r in group)  # the best: the highest mean deployed value, ties all best
        bests = [r["method"] for r in group if top - float(r["value"]) <= 1e-9 * max(1.0, abs(top))]
        assert [r["method"] for r in group if r["best"] == "True"] == bests
        for r in group:
            assert (r["p_vs_best"] == "nan") == (r["method"] in bests)


def test_the_best_is_one_method_in_the_table_the_summary_and_the_figures(run_dir, tmp_path):
    """In a compare of two folders, the summary's best, its p vs best and the reliability figure's reference are
    the same method, on one definition; a tie is never broken by name."""
    import shutil

    from mwurl_cli.analysis.comparable import best_labels

    other = Path(shutil.copytree(run_dir, tmp_path / "other"))
    result = compare_runs([run_dir, other], tmp_path / "both")
    assert {r["method"] for r in result.rows} >= {"q-learning [A]", "q-learning [B]"}  # short labels, and their key
    assert f"folders: A = {run_dir}; B = {other}" in result.notes
    for m in result.mazes:
        rows = [r for r in result.rows if r["maze"] == m.maze]
        bests = [r["method"] for r in rows if r["best"]]
        assert bests and m.best == bests[0] and set(m.improvement) == {r["method"] for r in rows} - set(bests)
    values = {"b": np.array([1.0, 2.0]), "a": np.array([1.5, 1.5 + 1e-12]), "c": np.array([0.0, 1.0])}
    assert best_labels(values) == ["b", "a"] and best_labels({"a": values["a"]}) == []


def test_plotted_lines_are_the_csv_means(run_dir):
    mazes = figure_data(collect([load_run(run_dir, column_kinds())]))
    (open5,) = [m for m in mazes if m.maze == "open5"]
    ax = plot_value(open5.curves, open5.optimal, 0, ax=Figure().subplots())
    lines = {line.get_label().lstrip("_"): line for line in ax.get_lines()}
    deployed = {c.label for c in open5.curves}
    assert deployed | {"optimal"} <= set(lines) and len(open5.curves) >= 3
    assert set(lines) - deployed - {"optimal"} == {
        "q-learning: behaviour",
        "policy-experts: behaviour",
        "reward-experts: behaviour",
    }  # epsilon-greedy and rounds
    evals = table(run_dir / "evals.csv")
    points = sorted({int(r["episode"]) for r in evals})
    for label, line in lines.items():
        if label == "optimal":
            continue
        method, column = (label[: -len(": behaviour")], "behaviour_value") if ": " in label else (label, "value")
        means = [
            np.mean(
                [
                    float(r[column])
                    for r in evals
                    if r["maze"] == "open5" and r["method"] == method and int(r["episode"]) == p
                ]
            )
            for p in points
        ]
        np.testing.assert_allclose(line.get_xdata(), points)
        np.testing.assert_allclose(line.get_ydata(), means, atol=1e-12)
    optimal = {float(r["optimal"]) for r in evals if r["maze"] == "open5"}
    assert len(optimal) == 1 and lines["optimal"].get_ydata()[0] == optimal.pop()
    ax = plot_returns(open5.curves, 1, ax=Figure().subplots())
    episodes = table(run_dir / "episodes.csv")
    q = [float(r["return"]) for r in episodes if r["maze"] == "open5" and r["method"] == "q-learning"]
    by_episode = np.array(q).reshape(3, 60)  # seeds in order, episodes in order (one worker)
    q_line = next(line for line in ax.get_lines() if line.get_label() == "q-learning")
    np.testing.assert_allclose(q_line.get_ydata(), by_episode.mean(axis=0), atol=1e-12)


@pytest.mark.slow
def test_compare_a_folder_writes_figures_and_changes_no_row(run_dir):
    before = digest(run_dir)
    result = CliRunner().invoke(app, ["compare", str(run_dir), "--format", "svg"])
    assert result.exit_code == 0, result.output
    assert digest(run_dir) == before
    figures = sorted(p.name for p in (run_dir / "plots").iterdir())
    for name in (
        "open5-learning.svg",
        "open5-policies.svg",
        "open5-policy-experts-regret.svg",
        "open5-reward-experts-weights.svg",
        "tiny-learning.svg",
    ):
        assert name in figures
    assert f"summary: {run_dir / 'summary.csv'}" in result.output and "figure: " in result.output


@pytest.mark.slow
def test_two_folders_with_different_methods_and_what_is_left_out(run_dir, tmp_path):
    methods = CONFIG[CONFIG.index("methods:") :]
    other_config = CONFIG.replace(methods, "methods:\n  actor-critic: {}\n  q-learning: {alpha: 0.2}\n")
    other = run_experiment(
        load_config(write(tmp_path / "o.yaml", other_config), ["seeds=2"]), tmp_path / "r", RunOptions(jobs=1)
    ).run_dir
    changed = run_experiment(
        load_config(write(tmp_path / "m.yaml", CONFIG.replace("max_steps: 40", "max_steps: 30")), ["seeds=1"]),
        tmp_path / "r",
        RunOptions(jobs=1),
    ).run_dir
    out = tmp_path / "cmp"
    result = CliRunner().invoke(app, ["compare", str(run_dir), str(other), str(changed), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert f"left out q-learning on open5 from {changed}: its max_steps differ" in result.output
    folder = out  # --out DIR: into DIR itself
    labels = {r["method"] for r in table(folder / "summary.csv")}
    assert labels == {"q-learning [A]", "q-learning [B]", "policy-experts [A]", "actor-critic", "reward-experts [A]"}
    assert f"folders: A = {run_dir}; B = {other}; C = {changed}" in result.output
    assert (folder / "plots" / "open5-learning.png").is_file()
    again = CliRunner().invoke(app, ["compare", str(run_dir), str(other), "--out", str(out), "--no-plots"])
    assert again.exit_code == 0, again.output  # an earlier comparison's folder takes the new one
    refused = CliRunner().invoke(app, ["compare", str(run_dir), str(other), "--out", str(tmp_path / "r")])
    assert refused.exit_code == 2 and "which no comparison wrote" in refused.output


def test_unfinished_seeds_are_left_out_and_said(run_dir, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    lines = (copy / "episodes.csv").read_text().splitlines()
    keep = [line for line in lines if not (line.startswith("q-learning,open5,2,") and int(line.split(",")[3]) >= 30)]
    (copy / "episodes.csv").write_text("\n".join(keep) + "\n")
    # as a run stopped in that task, before its first checkpoint
    rewrite_journal(copy, lambda label: label != "q-learning/open5/seed 2", status="interrupted")
    result = compare_runs([copy], copy, figures=False)
    assert any("left out seed 2 of q-learning on open5" in n and "30 of 60 episodes" in n for n in result.notes)
    row = next(r for r in result.rows if r["maze"] == "open5" and r["method"] == "q-learning")
    assert row["seeds"] == 2


@pytest.mark.parametrize(
    "damage, words",
    [
        (lambda d: (d / "evals.csv").write_text((d / "evals.csv").read_text()[:-20]), "evals.csv:"),
        (
            lambda d: (d / "episodes.csv").write_text(
                "method,maze,seed,episode,return,discounted_return,steps,goal\nq,m,x,0,1,1,1,1\n"
            ),
            "episodes.csv:2: column 'seed' holds 'x'",
        ),
        (lambda d: (d / "manifest.json").write_text("{broken"), "manifest.json: corrupt manifest"),
        (lambda d: (d / "episodes.csv").unlink(), "episodes.csv: missing"),
    ],
)
def test_corrupt_folders_give_one_clear_line(run_dir, tmp_path, damage, words):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    damage(copy)
    result = CliRunner().invoke(app, ["compare", str(copy)])
    assert result.exit_code == 2 and words in result.output and "Traceback" not in result.output, result.output


def test_not_a_results_folder_and_bad_format(tmp_path):
    result = CliRunner().invoke(app, ["compare", str(tmp_path)])
    assert result.exit_code == 2 and "not a results folder" in result.output
    done = subprocess.run(
        [*mwurl_command(), "compare", str(tmp_path), "--format", "gif"], capture_output=True, text=True
    )
    assert done.returncode == 2 and done.stdout == "" and len(done.stderr.splitlines()) == 1, done.stderr
    assert "error: mwurl compare: Invalid value for '--format': 'gif' is not one of 'png', 'svg', 'pdf'" in done.stderr
    result = CliRunner().invoke(app, ["compare", str(tmp_path / "nothing")])
    assert result.exit_code == 2 and "no such config file or results folder" in result.output


@pytest.mark.slow
def test_compare_a_config_runs_then_compares(tmp_path):
    config = write(tmp_path / "c.yaml", CONFIG.replace("episodes: 60", "episodes: 20").replace("seeds: 3", "seeds: 1"))
    result = CliRunner().invoke(
        app, ["compare", str(config), "--out", str(tmp_path / "res"), "--format", "pdf", "--jobs", "1", "--wide"]
    )
    assert result.exit_code == 0, result.output
    (folder,) = list((tmp_path / "res").iterdir())
    assert (folder / "plots" / "open5-learning.pdf").stat().st_size > 1000
    assert "(1 seed)" in result.output  # in the CI column: no interval from one seed


@pytest.mark.slow
def test_compare_after_run_rewrites_nothing_not_even_the_summary(tmp_path):
    config = write(tmp_path / "c.yaml", CONFIG.replace("episodes: 60", "episodes: 20"))
    assert CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "r"), "--jobs", "1"]).exit_code == 0
    (run_dir,) = list((tmp_path / "r").iterdir())
    before = {p.name: p.read_bytes() for p in run_dir.glob("*.csv")}
    assert "summary.csv" in before
    assert CliRunner().invoke(app, ["compare", str(run_dir)]).exit_code == 0
    assert {p.name: p.read_bytes() for p in run_dir.glob("*.csv")} == before


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(st.data())
def test_task_rows_finds_each_tasks_rows_however_the_tasks_interleave(data):
    """Each task's rows in episode order, its own rows in order but cut into pieces interleaved with other tasks'
    at random (as workers and resumes write them), or in one block each (a finished folder): the same groups as
    picking every task's rows one by one."""
    from mwurl_cli.folder.results import task_rows

    n_tasks = data.draw(st.integers(1, 5))
    tasks = [(m, z, s) for m in ("q", "ac") for z in ("a", "b") for s in (0, 1)][:n_tasks]
    starts = data.draw(st.lists(st.integers(0, 3), min_size=n_tasks, max_size=n_tasks))
    lengths = data.draw(st.lists(st.integers(1, 6), min_size=n_tasks, max_size=n_tasks))
    pieces = []
    for i, (first, length) in enumerate(zip(starts, lengths, strict=True)):
        cuts = sorted(data.draw(st.sets(st.integers(1, length - 1), max_size=3)) if length > 1 else [])
        bounds = [first, *(first + c for c in cuts), first + length]
        pieces.append([(i, range(a, b)) for a, b in zip(bounds, bounds[1:], strict=False)])
    order = []
    while any(pieces):  # each task's pieces in order, tasks taking turns at random
        i = data.draw(st.sampled_from([k for k, p in enumerate(pieces) if p]))
        order.append(pieces[i].pop(0))
    rows = [(i, e) for i, episodes in order for e in episodes]
    table = {
        "method": np.array([tasks[i][0] for i, _ in rows], dtype=object),
        "maze": np.array([tasks[i][1] for i, _ in rows], dtype=object),
        "seed": np.array([tasks[i][2] for i, _ in rows], dtype=np.int64),
        "episode": np.array([e for _, e in rows], dtype=np.int64),
    }
    got = task_rows(table, ("method", "maze", "seed"))
    expected = {tasks[i]: [r for r, (j, _) in enumerate(rows) if j == i] for i in range(n_tasks)}
    index = np.arange(len(rows))
    assert {k: index[v].tolist() for k, v in got.items()} == expected
    assert list(got) == sorted(expected, key=lambda k: expected[k][0])
