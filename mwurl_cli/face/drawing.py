"""`mwurl compare` as a person sees it: the comparison computed (`analysis.compare`), its figures drawn from the plain
data it returns (`figures`), the summary table printed; a signal stops it between figures with one line."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import typer

from mwurl_cli.analysis.compare import CompareResult, compare_runs
from mwurl_cli.errors import MwurlError
from mwurl_cli.face.running import finished_line, stoppable, title
from mwurl_cli.face.table import print_claims, print_summary
from mwurl_cli.folder.outputs import refuse_checked
from mwurl_cli.trace import moment


@dataclass(frozen=True)
class Shown:
    """How a comparison is shown: its figures' formats (none: no figures), the table's width, its legend."""

    formats: tuple[str, ...] = ("png",)
    wide: bool = False
    quiet: bool = False


def compare_folders(dirs: list[Path], out: Path | None, shown: Shown, ran: bool = False) -> None:
    """Compare results folders into `out` (one folder alone: into itself; several: a new results/compare-<stamp>,
    made only once every folder was read) and draw the figures in each of `shown.formats`."""
    target = _target(dirs, out)
    line = finished_line(dirs[0]) if ran else _compare_line(target)
    result = stoppable(line, lambda: _compared(dirs, target, shown.formats))
    for note in result.notes:
        typer.echo(f"note: {note}", err=True)
    print_summary(result.rows, title(result), shown.wide, shown.quiet)
    print_claims(result.claims)
    typer.echo(f"summary: {result.summary}")
    _say_figures(result.figures)


def plot_folders(dirs: list[Path], out: Path | None, formats: tuple[str, ...]) -> None:
    """The figures of results folders alone (`mwurl plot`): no table, the summary rewritten only where it is."""
    target = _target(dirs, out)
    result = stoppable(_compare_line(target), lambda: _compared(dirs, target, formats))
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


def _compared(dirs: list[Path], target: Path | Callable[[], Path], formats: tuple[str, ...]) -> CompareResult:
    result = compare_runs(dirs, target, figures=bool(formats))
    if formats:
        moment("drawing")
        for fmt in formats:
            result.figures += draw(result, result.out_dir / "plots", fmt)
    return result


def draw(result: CompareResult, folder: Path, fmt: str) -> list[Path]:
    """Every figure of a comparison in one format; returns the files written."""
    from mwurl_cli.figures.draw import draw_comparison, draw_sweep
    from mwurl_cli.figures.style import use_palette
    from mwurl_cli.methods import REGISTRY

    use_palette({spec.name: spec.colour for spec in REGISTRY.values()})
    paths: list[Path] = []
    for panels, heats in result.sweeps:
        paths += draw_sweep(panels, heats, folder, fmt)
    return paths + draw_comparison(result.mazes, folder, fmt)


def _target(dirs: list[Path], out: Path | None) -> Path | Callable[[], Path]:
    """Where a comparison goes: one folder alone into itself; `--out DIR` into DIR; else a new
    results/compare-<stamp>."""
    if out is not None:
        return _given_folder(out)
    return dirs[0] if len(dirs) == 1 else _new_folder(Path("results"))


#: What a comparison writes into its folder: anything else there means the folder is not one a comparison made.
COMPARISON_FILES = ("summary.csv", "plots", "sweep.csv")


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
