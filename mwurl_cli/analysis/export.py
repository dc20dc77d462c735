"""`mwurl export DIR --format parquet | tensorboard`: a results folder for other tools. The folder is checked first
as `mwurl compare` checks it (every value, every row accounted for); nothing in it changes.

- parquet (the optional extra `pip install 'mwurl[parquet]'` brings polars): every CSV as a Parquet file, for
  people who load large results into dataframes (polars, pandas, DuckDB, Spark). Each column has the type mwurl
  reads it as: method, maze and text columns as strings, counts as 64-bit integers, values as 64-bit floats (bit
  for bit the CSV's), an empty rating or standard error as null.
- tensorboard (`pip install 'mwurl[tensorboard]'` brings tensorboardX, which writes TensorBoard's event files
  without TensorFlow): one TensorBoard run per task, `<method>/<maze>/seed-<k>` (led by `point-<p>/` in a sweep),
  with scalars at each evaluation point, the step being the episodes done: evals.csv's columns by name (`value`,
  `success`, `gap`, `optimal`, `stationary`, `behaviour_value`, `behaviour_success`) and `return`, the mean return
  of the episodes since the point before. Every event carries the run's start time (the folder does not record
  when each episode ran). Exporting again replaces the event files mwurl wrote there before, nothing else.
"""

from __future__ import annotations

import importlib
import socket
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli import signals
from mwurl_cli.errors import MwurlError
from mwurl_cli.files import write_output
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.folder.layout import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS_2, EVALS_CSV, KINDS, SUMMARY_CSV
from mwurl_cli.folder.lock import FolderLock
from mwurl_cli.folder.manifest import EarlierFolder
from mwurl_cli.folder.outputs import refuse_checked
from mwurl_cli.folder.results import RunData, task_rows
from mwurl_cli.methods import column_kinds

FORMATS = ("parquet", "tensorboard")
#: evals.csv columns written as TensorBoard scalars (see the module).
SCALARS = ("value", "success", "gap", "optimal", "stationary", "behaviour_value", "behaviour_success")


def export_folder(run_dir: Path, out_dir: Path | None = None, fmt: str = "parquet") -> tuple[list[Path], list[str]]:
    """Write `run_dir` in format `fmt` under `out_dir` (default `run_dir/<fmt>`); returns the files written and
    notes (such as a folder of an earlier mwurl, exported without its row audit)."""
    from mwurl_cli.folder.audit import audit_folder
    from mwurl_cli.folder.results import load_run

    if fmt not in FORMATS:
        raise MwurlError(f"--format {fmt}: must be one of {', '.join(FORMATS)}")
    lib = _library(fmt)
    out_dir = Path(out_dir) if out_dir is not None else Path(run_dir) / fmt
    _check_out(out_dir, fmt)
    run = load_run(Path(run_dir), column_kinds())  # every value, each bad one named with its line
    notes = []
    inside = out_dir.resolve().is_relative_to(Path(run_dir).resolve())
    with FolderLock(run_dir) if inside else nullcontext():
        try:
            audit_folder(Path(run_dir), values=False, runnable=False, locked_here=inside)
        except EarlierFolder as e:
            notes.append(str(e))
        out_dir.mkdir(parents=True, exist_ok=True)
        return {"parquet": _parquet, "tensorboard": _tensorboard}[fmt](lib, run, out_dir), notes


def _check_out(out_dir: Path, fmt: str) -> None:
    """The folder the files go to: not a file, and not a folder (or a file) that a results folder checks."""
    refuse_checked(out_dir, f"{fmt} export")
    if out_dir.exists() and not out_dir.is_dir():
        raise MwurlError(f"--out {out_dir}: is a file, not a folder; give the folder the {fmt} files go to")


#: The optional library each format needs, by its module name.
LIBRARIES = {"parquet": "polars", "tensorboard": "tensorboardX"}


def _library(fmt: str) -> Any:
    """The library `fmt` needs, or one line saying how to install it."""
    try:
        return importlib.import_module(LIBRARIES[fmt])
    except ImportError:
        raise MwurlError(f"mwurl export --format {fmt} needs {LIBRARIES[fmt]}: pip install 'mwurl[{fmt}]'") from None


#: summary.csv's counts and its flag; its other columns are numbers that may be NaN (no interval) or inf (never).
SUMMARY_KINDS = {"seeds": "int", "episodes": "int", "reached_5pct": "int", "best": "text"}


def _summary_kinds(path: Path) -> dict[str, str]:
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    return {c: SUMMARY_KINDS.get(c, "optional") for c in header if c not in KINDS}


def _parquet(pl: Any, run: RunData, out_dir: Path) -> list[Path]:
    written = []
    summary = [SUMMARY_CSV] if (run.path / SUMMARY_CSV).is_file() else []
    kinds = {**column_kinds(), **({SUMMARY_CSV: _summary_kinds(run.path / SUMMARY_CSV)} if summary else {})}
    for name in [EPISODES_CSV, EVALS_CSV, *run.extras, *summary]:
        path = run.path / name
        prefix = {EPISODES_CSV: EPISODE_COLUMNS, EVALS_CSV: EVAL_COLUMNS_2}.get(name)
        table = read_csv(path, prefix, kinds.get(name))
        frame = pl.DataFrame({c: _series(pl, c, v, {**KINDS, **kinds.get(name, {})}) for c, v in table.items()})
        target = out_dir / f"{Path(name).stem}.parquet"
        written.append(write_output(target, frame.write_parquet, "Parquet file"))
        signals.check()
    return written


def _tensorboard(tbx: Any, run: RunData, out_dir: Path) -> list[Path]:
    from tensorboardX.proto.event_pb2 import Event
    from tensorboardX.proto.summary_pb2 import Summary

    started = _started(run.manifest)
    evals, episodes = _by_task(run.evals), _by_task(run.episodes)
    written = []
    for task, rows in evals.items():
        where = out_dir.joinpath(*task)
        for old in where.glob("events.out.tfevents.*"):
            old.unlink()
        points = run.evals["episode"][rows]
        returns = _means_between(run.episodes, episodes.get(task), points)
        path = where / f"events.out.tfevents.{int(started)}.{socket.gethostname()}"
        columns = [(c, run.evals[c][rows]) for c in SCALARS if c in run.evals] + [("return", returns)]
        events = [Event(wall_time=started, file_version="brain.Event:2")]
        for j, step in enumerate(points.tolist()):
            values = [Summary.Value(tag=t, simple_value=float(v[j])) for t, v in columns if not np.isnan(v[j])]
            events.append(Event(wall_time=started, step=step, summary=Summary(value=values)))
        written.append(write_output(path, lambda tmp, events=events: _records(tbx, tmp, events), "TensorBoard run"))
        signals.check()
    return written


def _records(tbx: Any, path: Path, events: list[Any]) -> None:
    """TensorBoard's record framing (length, data, their masked CRC32C) of each event, into one file."""
    writer = tbx.RecordWriter(str(path))
    for event in events:
        writer.write(event.SerializeToString())
    writer.close()


def _started(manifest: dict) -> float:
    from datetime import datetime

    try:
        return datetime.strptime(manifest["started"], "%Y-%m-%dT%H:%M:%S%z").timestamp()
    except (KeyError, TypeError, ValueError):
        return 0.0


def _by_task(table: dict[str, np.ndarray]) -> dict[tuple[str, ...], np.ndarray]:
    """Each task's row indices (see `results.task_rows`) by its run's path parts (see the module)."""
    keys = tuple(c for c in ("point", "method", "maze", "seed") if c in table)
    names = {"point": "point-{}", "method": "{}", "maze": "{}", "seed": "seed-{}"}
    index = np.arange(len(table.get("episode", ())))
    return {
        tuple(names[c].format(v) for c, v in zip(keys, key, strict=True)): index[rows]
        for key, rows in task_rows(table, keys).items()
    }


def _means_between(episodes: dict[str, np.ndarray], rows: np.ndarray | None, points: np.ndarray) -> np.ndarray:
    """The mean return of a task's episodes since the evaluation point before each point (NaN where none ran)."""
    if rows is None:
        return np.full(len(points), np.nan)
    done = episodes["episode"][rows] + 1  # episodes done after each row
    total = np.concatenate([[0.0], np.cumsum(episodes["return"][rows])])
    at = np.searchsorted(done, points, side="right")  # rows of episodes done by each point
    before = np.concatenate([[0], at[:-1]])
    count = at - before
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (total[at] - total[before]) / np.maximum(count, 1), np.nan)


def _series(pl, name: str, values: np.ndarray, kinds: dict[str, str]):
    kind = kinds.get(name, "float")
    if kind == "text" and name == "best" and set(values.tolist()) <= {"True", "False"}:  # summary.csv's flag
        return pl.Series(name, [v == "True" for v in values.tolist()], dtype=pl.Boolean)
    if kind == "text":
        return pl.Series(name, values.tolist(), dtype=pl.String)
    if kind == "optional":
        return pl.Series(name, values, dtype=pl.Float64, nan_to_null=True)
    return pl.Series(name, values, dtype=pl.Int64 if values.dtype.kind == "i" else pl.Float64)
