"""`mwurl compare` as a person sees it: the comparison computed (`analysis.compare`), its figures drawn from the plain
data it returns (`figures`), the summary table printed; a signal stops it between figures with one line."""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer

from mwurl_cli import __version__
from mwurl_cli.analysis.compare import CompareResult, compare_runs
from mwurl_cli.errors import MwurlError
from mwurl_cli.face.running import finished_line, stoppable, title
from mwurl_cli.face.table import print_claims, print_tables
from mwurl_cli.files import leftovers, read_json, write_output
from mwurl_cli.folder.outputs import refuse_checked
from mwurl_cli.trace import moment


@dataclass(frozen=True)
class Shown:
    """How a comparison is shown: its figures' formats (none: no figures), the table's width, its legend."""

    formats: tuple[str, ...] = ("png",)
    wide: bool = False
    quiet: bool = False
    per_maze: bool = False  # a suite: each maze's table and figures too, beside the aggregates across mazes


def compare_folders(dirs: list[Path], out: Path | None, shown: Shown, ran: bool = False) -> None:
    """Compare results folders into `out` (one folder alone: into itself; several: a new results/compare-<stamp>,
    made only once every folder was read) and draw the figures in each of `shown.formats`."""
    target = _target(dirs, out)
    line = finished_line(dirs[0]) if ran else _compare_line(target)
    result = stoppable(line, lambda: _compared(dirs, target, shown.formats, shown.per_maze))
    for note in result.notes:
        typer.echo(f"note: {note}", err=True)
    print_tables(result, title(result), shown.wide, shown.quiet, shown.per_maze)
    print_claims(result.claims)
    typer.echo(f"summary: {result.summary}")
    _say_figures(result.figures)


def plot_folders(dirs: list[Path], out: Path | None, formats: tuple[str, ...], per_maze: bool = False) -> None:
    """The figures of results folders alone (`mwurl plot`): no table, the summary rewritten only where it is."""
    target = _target(dirs, out)
    result = stoppable(_compare_line(target), lambda: _compared(dirs, target, formats, per_maze))
    for note in result.notes:
        typer.echo(f"note: {note}", err=True)
    _say_figures(result.figures)


def _say_figures(figures: list[Path]) -> None:
    if len(figures) > 12:
        folders = sorted({str(p.parent) for p in figures})
        typer.echo(f"figures: {len(figures)} in {', '.join(folders)}")
        return
    for path in figures:
        typer.echo(f"figure: {path}")


def _compared(
    dirs: list[Path], target: Path | Callable[[], Path], formats: tuple[str, ...], per_maze: bool = False
) -> CompareResult:
    start = warm_drawing() if formats else None  # the drawing processes load while the folders are read
    result = compare_runs(dirs, target, figures=bool(formats), per_maze=per_maze)
    if formats:
        for fmt in formats:
            result.figures += draw(result, result.out_dir / "plots", fmt, figures_source(dirs), start)
    return result


def warm_drawing() -> str:
    """Start loading what the drawing processes need, in the background (see run.pool.warm); returns their start
    method."""
    from mwurl_cli.figures.jobs import DRAWING_MODULES
    from mwurl_cli.run.pool import warm

    return warm(DRAWING_MODULES)


def draw(result: CompareResult, folder: Path, fmt: str, source: str, start: str | None = None) -> list[Path]:
    """Every figure of a comparison in one format, with its numbers beside it and the captions of all of them in
    folder/figures.json; returns the figure files written."""
    from mwurl_cli.figures.jobs import figure_jobs

    jobs = figure_jobs(result.mazes, result.sweeps, result.suite)
    moment("drawing")
    paths = draw_jobs(jobs, folder, fmt, start)
    write_captions(folder, jobs, paths, source)
    return paths


#: Figures are drawn in up to this many worker processes (each one's own matplotlib: figures are independent).
FIGURE_WORKERS = 4


def draw_jobs(jobs: list[Any], folder: Path, fmt: str, start: str | None = None) -> list[Path]:
    """Draw the figures of `jobs` into `folder`: in worker processes, one per core up to FIGURE_WORKERS, where
    there are two figures or more and two cores (a process costs more than it saves on one figure alone); in job
    order. `start`: how the workers start (`warm_drawing`'s answer; spawn by default). A signal stops the drawing
    between figures; a figure a stopped worker was writing leaves nothing."""
    from mwurl_cli.figures.worker import draw_one, drawn, ready_to_draw
    from mwurl_cli.run.pool import run_pool

    palette = {spec.name: spec.colour for spec in _methods()}
    workers = min(len(jobs), os.cpu_count() or 1, FIGURE_WORKERS)
    if workers < 2:
        ready_to_draw(palette, lambda _: None)
        return [draw_one((job, folder, fmt)) for job in jobs]
    paths: dict[int, Path] = {}

    def handle(i: int, event: Any) -> None:
        if i >= 0:
            paths[i] = event
            moment("figure")

    try:
        items = [(job, folder, fmt) for job in jobs]
        run_pool(drawn, items, workers, handle, prelude=(ready_to_draw, palette), start=start or "spawn")
    finally:
        for job in jobs:  # a worker killed while writing leaves its temporary file: none is kept
            for target in (folder / f"{job.stem}.{fmt}", folder / f"{job.stem}.csv"):
                for tmp in leftovers(target):
                    tmp.unlink(missing_ok=True)
    return [paths[i] for i in sorted(paths)]


def _methods() -> list[Any]:
    from mwurl_cli.methods import REGISTRY

    return list(REGISTRY.values())


#: The index of a plots/ folder: its figures' captions and the folders' state they were drawn from.
INDEX = "figures.json"


def figures_source(dirs: list[Path]) -> str:
    """What a comparison's figures are drawn from, as one digest: this mwurl's version and each folder's place and
    manifest (which a resume, an upgrade or a new task changes; comparing a folder does not)."""
    digest = hashlib.sha256(__version__.encode())
    for d in dirs:
        digest.update(str(Path(d).resolve()).encode() + b"\0" + (Path(d) / "manifest.json").read_bytes() + b"\0")
    return digest.hexdigest()


def write_captions(folder: Path, jobs: list[Any], paths: list[Path], source: str) -> None:
    """folder/figures.json: each figure drawn there (in every format drawn from the same source) with its maze,
    kind, method and caption, in the comparison's order, and the `figures_source` it was drawn from."""
    index = read_index(folder)
    files = {e["stem"]: e["files"] for e in index["figures"]} if index.get("source") == source else {}
    drawn = {p.stem: p.name for p in paths}
    entries = [
        {
            "stem": job.stem,
            "maze": job.maze,
            "kind": job.kind,
            "method": job.method,
            "caption": job.caption,
            "files": sorted({*files.get(job.stem, ()), drawn[job.stem]}),
        }
        for job in jobs
        if job.stem in drawn
    ]
    text = json.dumps({"format": 1, "source": source, "figures": entries}, indent=1) + "\n"
    write_output(folder / INDEX, lambda tmp: tmp.write_text(text, encoding="utf-8"), "figures' index")


def read_index(folder: Path) -> dict[str, Any]:
    """A plots/ folder's index (empty where there is none, or one that cannot be read: the figures are then drawn
    again)."""
    try:
        index = read_json(folder / INDEX, 16 << 20)
    except (OSError, ValueError):
        return {"figures": []}
    ok = isinstance(index, dict) and isinstance(index.get("figures"), list)
    if not ok or not all(isinstance(e, dict) and isinstance(e.get("files"), list) for e in index["figures"]):
        return {"figures": []}
    return index


def _target(dirs: list[Path], out: Path | None) -> Path | Callable[[], Path]:
    """Where a comparison goes: one folder alone into itself; `--out DIR` into DIR; else a new
    results/compare-<stamp>."""
    if out is not None:
        return _given_folder(out)
    return dirs[0] if len(dirs) == 1 else _new_folder(Path("results"))


#: What a comparison writes into its folder: anything else there means the folder is not one a comparison made.
COMPARISON_FILES = ("summary.csv", "plots", "sweep.csv", "aggregates.csv", "scores.csv")


def _given_folder(out: Path) -> Callable[[], Path]:
    """A function that makes `out` (a new or empty folder, or one an earlier comparison wrote) for the comparison."""
    refuse_checked(out, "comparison")
    if out.exists():
        if not out.is_dir():
            raise MwurlError(f"{out}: not a folder; give a folder for the comparison (nothing was written)")
        other = sorted(p.name for p in out.iterdir() if p.name not in COMPARISON_FILES and not _sweep_csv(p.name))
        if other:
            raise MwurlError(
                f"{out}: holds {other[0]}, which no comparison wrote; give a new or empty folder (nothing was written)"
            )

    def make() -> Path:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise MwurlError(f"{out}: cannot create the comparison's folder ({e.strerror or e})") from None
        return out

    return make


def _sweep_csv(name: str) -> bool:
    return name.startswith("sweep-") and name.endswith(".csv")


def _new_folder(base: Path) -> Callable[[], Path]:
    """A function that makes base/compare-<YYYYmmdd-HHMMSS> (-2, -3, ... beside one made in the same second)."""

    refuse_checked(base, "comparison")

    def make() -> Path:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        try:
            base.mkdir(parents=True, exist_ok=True)
            for i in range(1, 1000):
                path = base / (f"compare-{stamp}" if i == 1 else f"compare-{stamp}-{i}")
                try:
                    path.mkdir()
                    return path
                except FileExistsError:
                    continue
        except OSError as e:
            raise MwurlError(f"{base}: cannot create the comparison's folder ({e.strerror or e})") from None
        raise MwurlError(f"{base}: too many folders named compare-{stamp}")  # pragma: no cover

    return make


def _compare_line(out_dir: Path | Callable[[], Path]) -> str:
    """What a stopped comparison leaves: no row changed; of its summary and figures, each file there is whole (see
    `files.write_output`), some may be missing."""
    where = f"{out_dir}" if isinstance(out_dir, Path) else "the comparison's folder"
    return (
        f"interrupted: no row was changed; summary.csv and the figures in {where} may be missing (each one "
        "there is whole): mwurl plot writes the figures again"
    )
