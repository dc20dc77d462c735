"""mwurl export DIR --format parquet: every CSV as a typed Parquet file, bit for bit the values mwurl reads."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import THREE_METHODS, write
from typer.testing import CliRunner

from mwurl_cli.analysis.export import _summary_kinds
from mwurl_cli.cli import app
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.methods import column_kinds

pl = pytest.importorskip("polars", reason="the parquet extra is not installed: pip install -e '.[parquet]'")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    base = tmp_path_factory.mktemp("export")
    config = write(base / "x.yaml", THREE_METHODS.format(name="x"))
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(base / "out"), "--jobs", "1"])
    assert result.exit_code == 0, result.output
    (folder,) = list((base / "out").iterdir())
    return folder


def test_every_csv_becomes_a_parquet_file_with_the_same_values(run_dir, tmp_path):
    result = CliRunner().invoke(app, ["export", str(run_dir), "--out", str(tmp_path / "pq")])
    assert result.exit_code == 0, result.output
    csvs = sorted(p.stem for p in run_dir.glob("*.csv"))
    assert sorted(p.stem for p in (tmp_path / "pq").glob("*.parquet")) == csvs and len(csvs) >= 6
    assert "summary" in csvs
    kinds = {**column_kinds(), "summary.csv": _summary_kinds(run_dir / "summary.csv")}
    for name in csvs:
        frame = pl.read_parquet(tmp_path / "pq" / f"{name}.parquet")
        table = read_csv(run_dir / f"{name}.csv", kinds=kinds.get(f"{name}.csv"))
        assert frame.columns == list(table) and frame.height == len(next(iter(table.values())))
        for column, values in table.items():
            got = frame[column]
            if values.dtype == object and got.dtype == pl.Boolean:  # summary.csv's flag
                assert column == "best" and [str(v) for v in got.to_list()] == values.tolist()
            elif values.dtype == object:
                assert got.dtype == pl.String and got.to_list() == values.tolist()
            elif values.dtype.kind == "i":
                assert got.dtype == pl.Int64 and np.array_equal(got.to_numpy(), values)
            else:  # floats bit for bit; an empty value (NaN when read) is null
                assert got.dtype == pl.Float64
                filled = got.fill_null(np.nan).to_numpy()
                assert np.array_equal(
                    filled.view(np.int64)[~np.isnan(values)], values.view(np.int64)[~np.isnan(values)]
                )
                assert (got.is_null().to_numpy() == np.isnan(values)).all() or not np.isnan(values).any()
    summary = pl.read_parquet(tmp_path / "pq" / "summary.parquet")
    assert summary["seeds"].dtype == pl.Int64 and summary["method"].dtype == pl.String
    assert summary["best"].dtype == pl.Boolean and summary["best"].sum() >= 1  # a flag, not the text "True"
    evals = pl.read_parquet(tmp_path / "pq" / "evals.parquet")
    exact = evals.filter(pl.col("method") == "q-learning")["behaviour_se"]
    assert exact.null_count() == len(exact)  # exact behaviour values: no standard error


def test_the_default_place_is_inside_the_folder_and_the_folder_stays_sound(run_dir):
    result = CliRunner().invoke(app, ["export", str(run_dir)])
    assert result.exit_code == 0, result.output
    assert (run_dir / "parquet" / "episodes.parquet").is_file()
    assert CliRunner().invoke(app, ["check", str(run_dir)]).exit_code == 0


def test_a_damaged_folder_is_one_line_and_nothing_is_written(run_dir, tmp_path):
    import shutil

    folder = shutil.copytree(run_dir, tmp_path / "f")
    text = (folder / "episodes.csv").read_text().splitlines(keepends=True)
    (folder / "episodes.csv").write_text("".join(text[:5] + text[6:]))  # a row lost
    result = CliRunner().invoke(app, ["export", str(folder), "--out", str(tmp_path / "pq")])
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert "episodes.csv" in lines[0] and not (tmp_path / "pq").exists()


def test_without_polars_it_says_how_to_get_it(run_dir, monkeypatch):
    monkeypatch.setitem(sys.modules, "polars", None)
    result = CliRunner().invoke(app, ["export", str(run_dir)])
    assert result.exit_code == 2 and "pip install 'mwurl[parquet]'" in result.output
    assert CliRunner().invoke(app, ["export", str(run_dir), "--format", "feather"]).exit_code == 2


BIG = f"""\
name: big
mazes: [{__import__("conftest").ROOT}/mazes/tiny.txt]
rewards: {{step: -1, goal: 0, hole: -10}}
episodes: 12000
max_steps: 30
seeds: 2
eval_every: {{log: 20}}
methods:
  q-learning: {{alpha: 0.5}}
  grid-experts: {{}}
"""


def _same(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        if a[k].dtype == object:
            assert a[k].tolist() == b[k].tolist(), k
        else:
            assert a[k].tobytes() == b[k].tobytes(), k  # bit for bit, -0.0 and NaN included


@pytest.mark.slow
def test_large_files_are_read_by_polars_with_the_csv_modules_values(tmp_path, monkeypatch):
    import mwurl_cli.folder.csvs as csvs
    from mwurl_cli.folder.layout import KINDS

    config = write(tmp_path / "big.yaml", BIG)
    assert CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out")]).exit_code == 0
    (folder,) = list((tmp_path / "out").iterdir())
    path = folder / "episodes.csv"
    assert path.stat().st_size > csvs.COLUMNAR_BYTES  # the default path: polars reads it
    header = path.read_text().partition("\n")[0].split(",")
    assert csvs._read_columnar(path, header, [KINDS.get(c, "float") for c in header]) is not None
    fast = read_csv(path)
    monkeypatch.setattr(csvs, "COLUMNAR_BYTES", 10**15)  # the csv module's path, for the same file
    _same(fast, read_csv(path))
    monkeypatch.undo()
    lines = path.read_text().splitlines()
    lines[5000] = lines[5000].rsplit(",", 1)[0] + ",x"  # not a number: polars declines, the csv path names the line
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(Exception, match="episodes.csv:5001: column 'goal' holds 'x'"):
        read_csv(path)


def scalars(run: Path) -> dict[str, list]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run), size_guidance={"scalars": 0})
    events.Reload()
    return {tag: events.Scalars(tag) for tag in events.Tags()["scalars"]}


def test_tensorboard_has_a_run_per_task_with_the_evaluation_points_as_scalars(run_dir, tmp_path):
    """Read back with TensorBoard's own reader: each task's scalars are its evals.csv rows (as float32, TensorBoard's
    scalar type) at their episodes, and `return` the mean return of the episodes since the point before, computed
    here row by row."""
    out = tmp_path / "tb"
    result = CliRunner().invoke(app, ["export", str(run_dir), "--format", "tensorboard", "--out", str(out)])
    assert result.exit_code == 0, result.output
    evals = read_csv(run_dir / "evals.csv", kinds=column_kinds().get("evals.csv"))
    episodes = read_csv(run_dir / "episodes.csv")
    tasks = sorted({(m, z, int(s)) for m, z, s in zip(evals["method"], evals["maze"], evals["seed"], strict=True)})
    runs = sorted(p.parent for p in out.rglob("events.out.tfevents.*"))
    assert runs == sorted(out / m / z / f"seed-{s}" for m, z, s in tasks)
    assert f"wrote: {len(tasks)} TensorBoard runs" in result.output
    for m, z, s in tasks:
        got = scalars(out / m / z / f"seed-{s}")
        mine = (evals["method"] == m) & (evals["maze"] == z) & (evals["seed"] == s)
        points = evals["episode"][mine]
        for tag in ("value", "success", "gap", "optimal", "stationary", "behaviour_value", "behaviour_success"):
            assert [e.step for e in got[tag]] == points.tolist()
            assert [e.value for e in got[tag]] == np.float32(evals[tag][mine]).tolist(), tag
        ep = (episodes["method"] == m) & (episodes["maze"] == z) & (episodes["seed"] == s)
        returns = dict(zip(episodes["episode"][ep].tolist(), episodes["return"][ep].tolist(), strict=True))
        expected = []
        for before, point in zip([0, *points[:-1].tolist()], points.tolist(), strict=True):
            stretch = [returns[e] for e in range(before, point)]
            if stretch:
                expected.append((point, np.float32(sum(stretch) / len(stretch))))
        assert [e.step for e in got["return"]] == [step for step, _ in expected]
        np.testing.assert_allclose([e.value for e in got["return"]], [v for _, v in expected], rtol=1e-6)


@pytest.mark.slow
def test_tensorboard_export_again_replaces_its_events_and_a_sweep_leads_with_the_point(tmp_path):
    from conftest import ROOT

    config = write(
        tmp_path / "s.yaml",
        f"mazes: [{ROOT}/mazes/tiny.txt]\nepisodes: 30\nseeds: 2\neval_every: 10\n"
        "methods: {q-learning: {alpha: 0.5}}\nsweep: {params: {methods.q-learning.alpha: [0.2, 0.8]}}\n",
    )
    assert CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out")]).exit_code == 0
    (folder,) = list((tmp_path / "out").iterdir())
    for _ in range(2):
        result = CliRunner().invoke(app, ["export", str(folder), "--format", "tensorboard"])
        assert result.exit_code == 0, result.output
    runs = sorted(p.parent.relative_to(folder / "tensorboard") for p in folder.rglob("events.out.tfevents.*"))
    assert [str(r) for r in runs] == [f"point-{p}/q-learning/tiny/seed-{s}" for p in (0, 1) for s in (0, 1)]
    assert [e.step for e in scalars(folder / "tensorboard" / runs[0])["value"]] == [0, 10, 20, 30]
    assert CliRunner().invoke(app, ["check", str(folder)]).exit_code == 0


def test_without_tensorboardx_it_says_how_to_get_it(run_dir, monkeypatch):
    monkeypatch.setitem(sys.modules, "tensorboardX", None)
    result = CliRunner().invoke(app, ["export", str(run_dir), "--format", "tensorboard"])
    assert result.exit_code == 2 and "pip install 'mwurl[tensorboard]'" in result.output


def test_rows_out_of_order_are_grouped_as_rows_in_order(run_dir):
    """An interrupted folder's rows need not be in plan order: each task's rows are found, in episode order."""
    from mwurl_cli.analysis.export import _by_task

    table = read_csv(run_dir / "episodes.csv")
    shuffled = np.random.default_rng(0).permutation(len(table["episode"]))
    mixed = {c: v[shuffled] for c, v in table.items()}
    plain, found = _by_task(table), _by_task(mixed)
    assert sorted(plain) == sorted(found) and len(plain) > 3
    for task, rows in plain.items():
        for c in table:
            assert mixed[c][found[task]].tolist() == table[c][rows].tolist()
