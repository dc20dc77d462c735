"""The runner and the results folder: layout, manifest, exact evaluation rows, seeds independent of scheduling."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT
from folders import finished
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.config.load import load_config
from mwurl_cli.config.plan import eval_points
from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.folder.results import place_folder
from mwurl_cli.methods import column_kinds
from mwurl_cli.run.runner import RunOptions, run_experiment


def rows(path):
    with open(path, newline="") as f:
        return sorted(tuple(r) for r in csv.reader(f))


def run(config, out, **kw):
    return run_experiment(config, out, RunOptions(**kw)).run_dir


def test_results_folder_layout(small_config, tmp_path):
    cfg = load_config(small_config)
    run_dir = run(cfg, tmp_path / "res", jobs=1)
    assert run_dir.name.startswith("small-")
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["seeds"] == [0, 1, 2] and len(finished(run_dir)) == 3
    assert yaml.safe_load((run_dir / "config.yaml").read_text())["episodes"] == 40
    episodes = read_csv(run_dir / "episodes.csv", ("method", "maze", "seed", "episode", "return"))
    assert len(episodes["episode"]) == 3 * 40
    evals = read_csv(
        run_dir / "evals.csv", ("method", "maze", "seed", "episode", "value", "success", "optimal", "gap", "stationary")
    )
    assert sorted(set(evals["episode"].tolist())) == [0, 10, 20, 30, 40]
    assert (evals["gap"] >= -1e-9).all() and (evals["optimal"] == -7).all()  # 8 moves, the last into the goal pays 0


def test_eval_points_include_start_and_end(small_config):
    cfg = load_config(small_config, ["episodes=25"])
    assert eval_points(cfg) == [0, 10, 20, 25]


@pytest.mark.slow
def test_seed_rows_do_not_depend_on_other_seeds_order_or_jobs(small_config, tmp_path):
    all_seeds = run(load_config(small_config), tmp_path / "a", jobs=1)
    alone = run(load_config(small_config, ["seeds=[1]"]), tmp_path / "b", jobs=1)
    parallel = run(load_config(small_config), tmp_path / "c", jobs=2)
    again = run(load_config(small_config), tmp_path / "d", jobs=1)
    for name in ("episodes.csv", "evals.csv"):
        assert rows(all_seeds / name) == rows(parallel / name) == rows(again / name)
        seed1 = [r for r in rows(all_seeds / name) if r[2] == "1"]
        assert seed1 == [r for r in rows(alone / name) if r[0] != "method"]
        assert len(seed1) > 0


def test_speed_is_the_tasks_own_compute_without_compiling(small_config, tmp_path):
    from mwurl_cli.analysis.compare import compare_runs

    run_dir = run(load_config(small_config), tmp_path / "res", jobs=1)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["kernels"]["processes"] == 1 and manifest["kernels"]["seconds"] > 0
    lines = [json.loads(line.partition(" ")[2]) for line in (run_dir / "tasks.journal").read_text().splitlines()]
    for t in lines:  # the warm-up compiled (or loaded) every kernel before the first task
        assert t["compile_seconds"] == 0 and t["steps"] > 0 and t["seconds"] > 0
    steps, seconds = sum(t["steps"] for t in lines), sum(t["seconds"] for t in lines)
    (row,) = compare_runs([run_dir], tmp_path / "cmp", figures=False).rows
    assert row["steps_per_second"] == pytest.approx(steps / seconds, rel=1e-12)
    assert row["wall_seconds"] == pytest.approx(seconds, rel=1e-12)


def test_never_overwrites_a_results_folder(tmp_path):
    def filled() -> Path:
        tmp = tmp_path / f".x.{len(list(tmp_path.iterdir()))}.partial"
        tmp.mkdir()
        (tmp / "a").write_text("a")
        return tmp

    first = place_folder(tmp_path, "x", filled(), now=0)
    second = place_folder(tmp_path, "x", filled(), now=0)
    assert first != second and (first / "a").exists() and (second / "a").exists()


def test_a_placed_folder_is_synced_into_its_parent(tmp_path, monkeypatch):
    """The rename that makes a results folder appear is followed by an fsync of the folder it appears in."""
    import mwurl_cli.files as files

    synced, fsync = [], os.fsync
    monkeypatch.setattr(files.os, "fsync", lambda fd: (synced.append(os.readlink(f"/proc/self/fd/{fd}")), fsync(fd)))
    tmp = tmp_path / ".x.partial"
    tmp.mkdir()
    placed = place_folder(tmp_path, "x", tmp, now=0)
    assert placed.is_dir() and synced == [str(tmp_path)]


def test_unwritable_output(tmp_path, small_config):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(MwurlError, match="cannot create the results folder"):
        run(load_config(small_config), blocker / "sub")


def test_wind_must_fit_the_maze(small_config, tmp_path):
    with pytest.raises(MwurlError, match="dynamics.wind lists 2 columns but .* is 5 wide"):
        run(load_config(small_config, ["dynamics.wind=[1, 0]"]), tmp_path)


def test_corrupt_csv_names_file_and_line(small_config, tmp_path):
    run_dir = run(load_config(small_config), tmp_path, jobs=1)
    path = run_dir / "episodes.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:5] + [lines[5][:9]] + lines[6:]) + "\n")
    with pytest.raises(MwurlError, match=r"episodes.csv:6: .* truncated"):
        read_csv(path, ("method", "maze", "seed", "episode", "return"))
    path.write_text("\n".join(lines[:3] + [lines[3].replace(",0,", ",x,", 1)]) + "\n")
    with pytest.raises(MwurlError, match=r"episodes.csv:4: column 'seed' holds 'x'"):
        read_csv(path, ("method", "maze", "seed", "episode", "return"))


@pytest.mark.parametrize(
    ("column", "value", "words"),
    [
        ("return", "1.5.2", "column 'return' holds '1.5.2', not a number"),
        ("return", "", "column 'return' holds '', not a number"),
        ("steps", "3.0", "column 'steps' holds '3.0', not an integer"),
        ("steps", "--3", "column 'steps' holds '--3', not an integer"),
    ],
)
def test_a_bad_value_is_named_with_its_line(tmp_path, column, value, words):
    header = "method,maze,seed,episode,return,discounted_return,steps,goal"
    rows = [f"q-learning,open5,0,{e},-{e}.25,-1e-3,{e + 1},0" for e in range(4)]
    fields = rows[2].split(",")
    fields[header.split(",").index(column)] = value
    rows[2] = ",".join(fields)
    path = tmp_path / "episodes.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    with pytest.raises(MwurlError, match=f"episodes.csv:4: {words}"):
        read_csv(path)


def test_values_read_back_exactly(tmp_path):
    values = [0.1, -1e-320, 5e-324, 1.7976931348623157e308, -0.0, 1 / 3]
    path = tmp_path / "feedback.csv"
    rating = [repr(v) for v in values]
    rating[2] = ""  # a skipped round
    path.write_text("round,rating,loss\n" + "".join(f"{i + 1},{rating[i]},{v!r}\n" for i, v in enumerate(values)))
    data = read_csv(path, kinds=column_kinds()["feedback.csv"])  # the kinds reward-experts declares
    assert data["round"].dtype == np.int64 and data["round"].tolist() == [1, 2, 3, 4, 5, 6]
    np.testing.assert_array_equal(data["loss"].view(np.int64), np.array(values).view(np.int64))
    assert np.isnan(data["rating"][2]) and data["rating"][3] == values[3]


LOG_CONFIG = f"""\
name: logpoints
mazes: [{ROOT}/mazes/open5.txt]
rewards: {{step: -1, goal: 0}}
episodes: 3000
max_steps: 50
seeds: 2
eval_every: {{log: 20}}
methods:
  q-learning: {{alpha: 0.5}}
"""


@pytest.mark.slow
def test_eval_every_log_spreads_points_and_runs_resumes_and_checks(tmp_path):
    config = tmp_path / "log.yaml"
    config.write_text(LOG_CONFIG)
    points = eval_points(load_config(config))
    assert points[0] == 0 and points[-1] == 3000 and 15 <= len(points) <= 22
    gaps = np.diff(points)
    assert (gaps > 0).all() and gaps[-1] > 100 * gaps[1]  # dense at the start, sparse at the end
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    (run_dir,) = list((tmp_path / "out").iterdir())
    evals = read_csv(run_dir / "evals.csv")
    assert sorted(set(evals["episode"].tolist())) == points
    assert CliRunner().invoke(app, ["check", str(run_dir)]).exit_code == 0
    assert "log: 20" in (run_dir / "config.yaml").read_text()  # the folder's own config repeats it


@pytest.mark.parametrize(
    "value, words",
    [
        ("{log: 1}", "eval_every log must be an integer in [2, 10000]"),
        ("{lin: 5}", "eval_every must be an integer"),
        ("0", "eval_every must be an integer in [1, inf)"),
    ],
)
def test_bad_eval_every_is_one_line(tmp_path, value, words):
    config = tmp_path / "bad.yaml"
    config.write_text(LOG_CONFIG.replace("{log: 20}", value))
    result = CliRunner().invoke(app, ["check", str(config)])
    assert result.exit_code == 2 and words in result.output and "Traceback" not in result.output, result.output


def test_the_runs_summary_is_the_one_compare_writes(tmp_path):
    """mwurl run's summary.csv is the one mwurl compare DIR writes of the same folder, read back."""
    config = tmp_path / "log.yaml"
    config.write_text(LOG_CONFIG)
    assert CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out")]).exit_code == 0
    (run_dir,) = list((tmp_path / "out").iterdir())
    ran = (run_dir / "summary.csv").read_bytes()
    (run_dir / "summary.csv").unlink()
    assert CliRunner().invoke(app, ["compare", str(run_dir)]).exit_code == 0
    assert (run_dir / "summary.csv").read_bytes() == ran
