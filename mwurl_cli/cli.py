"""The mwurl command line: parse, call one library function, print, set the exit code."""

from __future__ import annotations

import functools
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer

from mwurl_cli import __version__
from mwurl_cli.errors import MwurlError, environment_error

app = typer.Typer(
    help="Run Multiplicative Weight Update methods and RL baselines on mazes, measured exactly against the optimum.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: click joins a docstring's lines; rich's help costs 0.15 s a command
)


class Feedback(str, Enum):
    human = "human"
    oracle = "oracle"
    replay = "replay"


class FigureFormat(str, Enum):
    png = "png"
    svg = "svg"
    pdf = "pdf"


def _missing(path: Path) -> str:
    """What a path that does not exist was meant to be, by its name."""
    if path.suffix in (".yaml", ".yml"):
        return "no such config file"
    return "no such config file or results folder (mwurl ls lists the results folders)"


class ValuesOf(str, Enum):
    optimal = "optimal"
    random = "random"


class ExportFormat(str, Enum):
    parquet = "parquet"
    tensorboard = "tensorboard"


SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override a config value by its dotted key, e.g. --set methods.q-learning.alpha=0.2 (repeatable; "
        "mwurl config lists the keys).",
    ),
]
ClusterOption = Annotated[
    str | None,
    typer.Option(
        "--cluster",
        metavar="ADDRESS",
        help="Run the tasks on a Dask cluster (pip install 'mwurl[dask]'): tcp://host:port, a scheduler file "
        "(scheduler.json) or local:N (N local worker processes); never changes a result.",
    ),
]
SweepOption = Annotated[
    list[str] | None,
    typer.Option(
        "--sweep",
        metavar="KEY=V1,V2,...",
        help="Sweep a dotted key over these values, e.g. --sweep methods.q-learning.alpha=0.1,0.3,0.5 (repeatable; "
        "the keys are crossed, and join the config's sweep: block). Every point is a config of its own.",
    ),
]
JobsOption = Annotated[int | None, typer.Option(help="Worker processes (default: all cores); never changes a result.")]
WideOption = Annotated[
    bool,
    typer.Option(
        "--wide", help="Print every column of the summary table, however wide the terminal (all are in summary.csv)."
    ),
]
QuietOption = Annotated[bool, typer.Option("--quiet", "-q", help="Leave out the table's legend.")]
FormatsOption = Annotated[
    list[FigureFormat] | None,
    typer.Option("--format", help="Figure file format, repeatable (--format png --format pdf); default png."),
]


PerMazeOption = Annotated[
    bool,
    typer.Option(
        "--per-maze",
        help="A suite: each maze's table and figures too (by default only the aggregates across its mazes).",
    ),
]


def _user_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn MwurlError, and an error of the machine rather than of mwurl (a full disk, a name too long, a folder that
    cannot be written, see `environment_error`), into one `error:` line on stderr and exit code 2; anything else is
    a bug (with its traceback)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except MwurlError as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(2) from None
        except OSError as e:
            line = environment_error(e)
            if line is None:
                raise
            typer.echo(f"error: {line}", err=True)
            raise typer.Exit(2) from None

    return wrapper


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mwurl {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """Run Multiplicative Weight Update methods and RL baselines on mazes, measured exactly against the optimum."""


@app.command()
@_user_errors
def run(
    config: Annotated[
        Path, typer.Argument(metavar="CONFIG", help="YAML experiment config, e.g. configs/quickstart.yaml.")
    ],
    method: Annotated[
        list[str] | None,
        typer.Option(
            "--method",
            "-m",
            help="Run only this method (repeatable): a config key such as policy-experts@q-star, or a registered name "
            "(all its variants; its defaults if the config lacks it).",
        ),
    ] = None,
    maze: Annotated[
        list[str] | None, typer.Option("--maze", help="Run on this maze file instead of the config's (repeatable).")
    ] = None,
    seeds: Annotated[int | None, typer.Option(help="Number of seeds (indices 0..N-1) instead of the config's.")] = None,
    episodes: Annotated[
        int | None, typer.Option(help="Episodes per method, maze and seed instead of the config's.")
    ] = None,
    set_: SetOption = None,
    sweep: SweepOption = None,
    out: Annotated[Path, typer.Option(help="Folder under which the results folder <name>-<timestamp> is made.")] = Path(
        "results"
    ),
    jobs: JobsOption = None,
    cluster: ClusterOption = None,
    feedback: Annotated[
        Feedback | None,
        typer.Option(
            help="Who rates the methods that take ratings (see mwurl methods): you at this terminal, a simulated "
            "person, or a recorded session; overrides the config."
        ),
    ] = None,
    wide: WideOption = False,
    quiet: QuietOption = False,
) -> None:
    """Run every method of CONFIG on its mazes and seeds; write CSV logs to a new results folder and print a summary.

    mwurl resume FOLDER finishes a run that was stopped (Ctrl-C, a full disk, a paused rating session)."""
    from mwurl_cli.config.changes import Changes, load_changed
    from mwurl_cli.face.running import execute, summarize

    changes = Changes(
        tuple(set_ or ()), tuple(sweep or ()), tuple(maze or ()), seeds, episodes, tuple(method or ()), _value(feedback)
    )
    loaded = load_changed(_config_file(config), changes)
    summarize(execute(loaded, out, jobs, loaded.cluster if cluster is None else cluster, changes.record()), wide, quiet)


def _value(choice: Enum | None) -> str | None:
    return None if choice is None else choice.value


def _config_file(path: Path) -> Path:
    """A config argument that is a results folder gets a line that says what to do with it."""
    if path.is_dir():
        raise MwurlError(
            f"{path}: is a folder; give a config file (a results folder goes on with: mwurl resume {path})"
        )
    return path


@app.command()
@_user_errors
def resume(
    folder: Annotated[Path, typer.Argument(help="The results folder of an interrupted run or a paused session.")],
    jobs: JobsOption = None,
    cluster: ClusterOption = None,
    wide: WideOption = False,
    quiet: QuietOption = False,
) -> None:
    """Finish an interrupted run (or a paused human session) in its own folder, exactly as if it had never stopped.

    The folder is checked first, as mwurl check checks it (its owner, its config and mazes, every row); each
    unfinished run continues from its last checkpoint."""
    from mwurl_cli.face.running import execute, summarize

    summarize(execute(None, folder, jobs, cluster), wide, quiet)


@app.command()
@_user_errors
def compare(
    targets: Annotated[
        list[Path],
        typer.Argument(
            metavar="CONFIG | RESULTS_DIR...",
            help="A YAML config to run and compare, or results folders to compare without rerunning.",
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            help="With a config: the folder under which the run is made (default results). With results folders: "
            "the folder the comparison is written into, made if needed (new, empty, or an earlier comparison's); "
            "by default one folder into itself, several into a new results/compare-<timestamp>."
        ),
    ] = None,
    format: FormatsOption = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Only the summary and the table: no figures.")] = False,
    per_maze: PerMazeOption = False,
    jobs: JobsOption = None,
    cluster: ClusterOption = None,
    set_: SetOption = None,
    sweep: SweepOption = None,
    wide: WideOption = False,
    quiet: QuietOption = False,
) -> None:
    """Run every method of CONFIG on the same mazes and seeds (or load finished RESULTS_DIRs), then write
    summary.csv and plots/: learning curves, rliable's interval estimates, performance profile, probability of
    improvement and sample efficiency, final policies, and each method's own figures. A suite (many mazes: a
    family, folder or glob) is aggregated across its mazes on exact normalized scores first (aggregates.csv,
    scores.csv and two figures; --per-maze: each maze's too). No row changes."""
    from mwurl_cli.config.changes import Changes, load_changed
    from mwurl_cli.face.drawing import Shown, compare_folders
    from mwurl_cli.face.running import execute

    if no_plots and format:
        raise MwurlError("--format chooses the figures' format, and --no-plots draws none; give one of them")
    shown = Shown(() if no_plots else tuple(f.value for f in format or [FigureFormat.png]), wide, quiet, per_maze)
    if len(targets) == 1 and targets[0].is_file():
        changes = Changes(tuple(set_ or ()), tuple(sweep or ()))
        cfg = load_changed(targets[0], changes)
        run_dir = execute(
            cfg, out or Path("results"), jobs, cfg.cluster if cluster is None else cluster, changes.record()
        ).run_dir
        compare_folders([run_dir], None, shown, ran=True)
        return
    for t in targets:
        if not t.is_dir():
            raise MwurlError(f"{t}: {_missing(t)}" if not t.exists() else f"{t}: give one config, or folders only")
    if set_ or sweep:
        raise MwurlError("--set and --sweep apply to a config; results folders are compared as they were run")
    compare_folders(list(targets), out, shown)


@app.command()
@_user_errors
def plot(
    folders: Annotated[list[Path], typer.Argument(metavar="RESULTS_DIR...", help="Results folders to draw.")],
    out: Annotated[
        Path | None,
        typer.Option(
            help="The folder the figures (and the summary) are written into, made if needed (new, empty, or an "
            "earlier comparison's); by default one folder into itself, several into a new results/compare-<timestamp>."
        ),
    ] = None,
    format: FormatsOption = None,
    per_maze: PerMazeOption = False,
) -> None:
    """Draw the figures of finished (or interrupted) results folders again, in the formats asked for, without the
    table: the comparison's figures into FOLDER/plots (several folders: a folder of their own). No row changes."""
    from mwurl_cli.face.drawing import plot_folders

    _folders(folders)
    plot_folders(list(folders), out, tuple(f.value for f in format or [FigureFormat.png]), per_maze)


def _folders(paths: list[Path]) -> None:
    for t in paths:
        if not t.is_dir():
            what = "no such results folder" if not t.exists() else "not a folder (give results folders)"
            raise MwurlError(f"{t}: {what}")


@app.command()
@_user_errors
def status(
    folders: Annotated[list[Path], typer.Argument(metavar="RESULTS_DIR...", help="Results folders, live or not.")],
    watch: Annotated[bool, typer.Option("--watch", help="Refresh until the run is no longer running.")] = False,
) -> None:
    """Where a run is: its status and command, tasks finished, running and left (per stage of a sweep), episodes and
    rows, time so far and left, the last event and any failure, a sweep's best point so far. Read-only: it never
    takes a folder's lock or changes a byte, so it works on a running folder too. Exit code: 0 running or complete,
    1 stopped (it prints the resume command), 2 not a sound results folder."""
    from mwurl_cli.face.status import lines_of, status_of
    from mwurl_cli.face.status import watch as watching

    _folders(folders)
    if watch:
        if len(folders) != 1:
            raise MwurlError("--watch follows one folder; give one")
        raise typer.Exit(watching(folders[0]))
    codes = []
    for folder in folders:
        s = status_of(folder)
        typer.echo("\n".join(lines_of(s)))
        codes.append(s.code)
    raise typer.Exit(max(codes))


class ListFormat(str, Enum):
    table = "table"
    csv = "csv"
    json = "json"


@app.command("ls")
@_user_errors
def list_folders(
    results: Annotated[Path, typer.Argument(metavar="[RESULTS_DIR]", help="Where the folders are.")] = Path("results"),
    sort: Annotated[
        str, typer.Option(help="Sort by: name, status, started, config, methods, seeds, episodes or size.")
    ] = "started",
    status: Annotated[
        str | None, typer.Option(help="Only folders of this status: running, complete, interrupted, failed, stopped.")
    ] = None,
    format: Annotated[ListFormat, typer.Option("--format", help="A table, or CSV or JSON for other tools.")] = (
        ListFormat.table
    ),
) -> None:
    """One line per results folder: name, status, when it started, its config, the overrides it was run with
    (--set, --sweep, ...), methods, mazes, seeds, episodes and size on disk. Read-only, like status."""
    from mwurl_cli.face.status import listing, print_listing, render_listing

    rows = listing(results, status, sort)
    if format is ListFormat.table:
        print_listing(rows)
    else:
        typer.echo(render_listing(rows, format.value), nl=False)


@app.command()
@_user_errors
def report(
    folders: Annotated[list[Path], typer.Argument(metavar="RESULTS_DIR...", help="Results folders to report.")],
    out: Annotated[Path | None, typer.Option(help="The HTML file (default FOLDER/report.html for one folder).")] = None,
) -> None:
    """One self-contained HTML page of results folders, to hand on: the comparison's table and figures (embedded),
    a section per method, a sweep's sensitivity figures and selection, and the provenance (versions, command,
    config and maze hashes, machine, timings). No network, no server; readable on a phone and printable. No row or
    checked file changes (the comparison is made aside); the page goes beside them, FOLDER/report.html, or to --out."""
    from mwurl_cli.face.report import write_report
    from mwurl_cli.face.running import stoppable

    _folders(folders)
    if out is None:
        if len(folders) != 1:
            raise MwurlError("several folders: say where the report goes with --out FILE.html")
        out = folders[0] / "report.html"
    path = stoppable("interrupted: the report was not written", lambda: write_report(list(folders), out))
    typer.echo(f"report: {path} ({path.stat().st_size / 2**20:.1f} MiB)")


@app.command()
@_user_errors
def export(
    folder: Annotated[Path, typer.Argument(help="A results folder (complete, or interrupted: its rows so far).")],
    format: Annotated[
        ExportFormat,
        typer.Option(
            "--format",
            help="parquet (pip install 'mwurl[parquet]') or tensorboard (pip install 'mwurl[tensorboard]').",
        ),
    ] = ExportFormat.parquet,
    out: Annotated[Path | None, typer.Option(help="Where the files go (default FOLDER/FORMAT).")] = None,
) -> None:
    """Write FOLDER for other tools: every CSV as Parquet, or TensorBoard scalars.

    parquet: every CSV of the folder (summary.csv too, where compare wrote it) as a Parquet file typed as mwurl reads
    it (polars, pandas, DuckDB). tensorboard: one TensorBoard run per task with its evaluation points as scalars
    (tensorboard --logdir OUT). The folder is checked first, as mwurl compare checks it; no row changes."""
    from mwurl_cli.analysis.export import export_folder

    written, notes = export_folder(folder, out, format.value)
    for note in notes:
        typer.echo(f"note: {note}", err=True)
    if format is ExportFormat.tensorboard:
        where = out if out is not None else folder / format.value
        typer.echo(f"wrote: {len(written)} TensorBoard runs in {where}; see them with: tensorboard --logdir {where}")
        return
    for path in written:
        typer.echo(f"wrote: {path}")


@app.command()
@_user_errors
def check(
    target: Annotated[
        Path, typer.Argument(metavar="CONFIG | RESULTS_DIR", help="A YAML experiment config, or a results folder.")
    ],
    set_: SetOption = None,
    sweep: SweepOption = None,
) -> None:
    """Validate CONFIG and its mazes without running anything; or check RESULTS_DIR as resume and compare would.

    For a folder the exit code says what it found: 0 sound and complete, 1 unfinished but resumable (the resume command is printed), 2 damaged (the first bad file and line is printed). mwurl config lists every key of a config."""  # noqa: E501 - typer keeps a docstring's line breaks
    from mwurl_cli.face.checking import check_config_file, check_folder

    if target.is_dir():
        if set_ or sweep:
            raise MwurlError("--set and --sweep apply to a config; a results folder is checked as it was run")
        raise typer.Exit(check_folder(target))
    if not target.exists():
        raise MwurlError(f"{target}: {_missing(target)}")
    check_config_file(target, tuple(set_ or ()), tuple(sweep or ()))


@app.command()
@_user_errors
def show(
    maze: Annotated[
        str,
        typer.Argument(
            help="Maze text file (mazes/maze10.txt) or Gymnasium environment (gym:Taxi-v4, "
            "gym:FrozenLake-v1?map_name=8x8)."
        ),
    ],
    values: Annotated[
        bool, typer.Option("--values", help="Shade cells by the optimal value and draw greedy arrows.")
    ] = False,
    config: Annotated[
        Path | None, typer.Option(help="Take dynamics, rewards, gamma and max_steps from this config.")
    ] = None,
    policy: Annotated[
        ValuesOf,
        typer.Option(
            help="With --values: the values of an optimal policy, or of the uniform random one (Sutton & Barto's "
            "Figure 4.1), with the greedy policy of those values."
        ),
    ] = ValuesOf.optimal,
) -> None:
    """Draw MAZE; with --values also its exact values (of an optimal policy, or of the random one) and a greedy
    policy, as arrows and, where the maze fits the terminal, as numbers. A gym: environment is drawn from its map
    where it has one (FrozenLake, CliffWalking), else listed state by state (Taxi)."""
    from mwurl_cli.face.show import show_maze

    show_maze(maze, values, config, policy.value)


@app.command()
@_user_errors
def methods(
    names: Annotated[
        list[str] | None, typer.Argument(metavar="[NAME]...", help="Only these methods (default: every one).")
    ] = None,
) -> None:
    """List the methods with their parameters, defaults and accepted values."""
    from mwurl_cli.face.reference import method_sections, print_sections

    print_sections(method_sections(names), ("parameter", "default", "accepts", "meaning"))


@app.command("config")
@_user_errors
def config_reference(
    markdown: Annotated[bool, typer.Option("--markdown", help="As Markdown (docs/config.md is this).")] = False,
) -> None:
    """List every key of a config (top level, dynamics, rewards, sweep) with its default and accepted values, and
    the maze format. A method's parameters: mwurl methods NAME."""
    from mwurl_cli.face.reference import config_sections, print_sections
    from mwurl_cli.face.reference import markdown as as_markdown

    headers = ("key", "default", "accepts", "meaning")
    if markdown:
        typer.echo(as_markdown(config_sections(), headers))
        return
    print_sections(config_sections(), headers)


maze_app = typer.Typer(help="Make maze files.", no_args_is_help=True, rich_markup_mode=None)
app.add_typer(maze_app, name="maze")


class FamilyName(str, Enum):
    perfect = "perfect"
    rooms = "rooms"
    open = "open"


@maze_app.command("generate")
@_user_errors
def maze_generate(
    family: Annotated[FamilyName, typer.Argument(help="perfect (one path between any two cells), rooms or open.")],
    size: Annotated[str, typer.Option("--size", help="WIDTHxHEIGHT, such as 15x15 (odd sides: perfect, rooms).")],
    out: Annotated[Path, typer.Option("--out", help="The folder the maze files go into (made if need be).")],
    count: Annotated[int, typer.Option("--count", help="How many mazes, 1 to 10,000.")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Maze i draws from SeedSequence([seed, i]).")] = 0,
    extra: Annotated[float, typer.Option("--extra", help="perfect, rooms: the fraction of walls opened.")] = 0.0,
    rooms: Annotated[int, typer.Option("--rooms", help="rooms: k, for k x k rooms.")] = 2,
    holes: Annotated[float, typer.Option("--holes", help="open: the chance of a hole in each cell.")] = 0.2,
    start: Annotated[str, typer.Option("--start", help="corner (top left) or random.")] = "corner",
    goal: Annotated[str, typer.Option("--goal", help="corner (bottom right), far or random.")] = "corner",
) -> None:
    """Write a family of mazes made from a seed as maze files into --out: the same files a config's family entry
    ({family: perfect, size: 15x15, count: 50, seed: 0}) runs on, byte for byte. A file already there with other
    text is refused (nothing is written)."""
    from mwurl_cli.face.mazes import generate_files

    raw = {"family": family.value, "size": size, "count": count, "seed": seed, "start": start, "goal": goal}
    raw |= {"extra": extra, "rooms": rooms, "holes": holes}
    generate_files(raw, out)
