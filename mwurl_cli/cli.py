"""The mwurl command line: parse, call one library function, print with rich, set the exit code."""

from __future__ import annotations

import functools
import shlex
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from mwurl_cli import __version__
from mwurl_cli.errors import MwurlError

app = typer.Typer(
    help="Run Multiplicative Weight Update methods and RL baselines on mazes, measured exactly against the optimum.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override a config value by its dotted key, e.g. --set methods.q-learning.alpha=0.2 (repeatable).",
    ),
]
ClusterOption = Annotated[
    str | None,
    typer.Option(
        "--cluster",
        metavar="ADDRESS",
        help="Run the tasks on a Dask cluster (pip install 'mwurl\\[dask]'): tcp://host:port, a scheduler file "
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


WideOption = Annotated[
    bool,
    typer.Option(
        "--wide", help="Print every column of the summary table, however wide the terminal (all are in summary.csv)."
    ),
]


def _user_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn MwurlError into one `error:` line on stderr and exit code 2; anything else is a bug (with its traceback)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except MwurlError as e:
            typer.echo(f"error: {e}", err=True)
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
    config: Annotated[Path | None, typer.Argument(help="YAML experiment config, e.g. configs/quickstart.yaml.")] = None,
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
    jobs: Annotated[
        int | None, typer.Option(help="Worker processes (default: all cores); never changes a result.")
    ] = None,
    cluster: ClusterOption = None,
    resume: Annotated[
        Path | None,
        typer.Option(
            help="Finish an interrupted run (or a paused human session) in its results folder, exactly as if it had "
            "never stopped."
        ),
    ] = None,
    feedback: Annotated[
        str | None,
        typer.Option(
            help="Who rates the methods that take ratings (see mwurl methods): human (you, at this terminal), "
            "oracle or replay; overrides the config."
        ),
    ] = None,
    wide: WideOption = False,
) -> None:
    """Run every method of CONFIG on its mazes and seeds; write CSV logs to a new results folder and print a summary."""
    options = {
        "mazes": (maze, "--maze") if maze else None,
        "seeds": (seeds, "--seeds") if seeds is not None else None,
        "episodes": (episodes, "--episodes") if episodes is not None else None,
    }
    if resume is not None:
        if config is not None or method or set_ or feedback or sweep or any(options.values()):
            raise MwurlError("--resume takes the folder's own config; give no CONFIG and no options that change it")
        result = _execute(None, resume, jobs, cluster)
    else:
        if config is None:
            raise MwurlError("give a CONFIG to run (e.g. mwurl run configs/quickstart.yaml) or --resume RESULTS_DIR")
        loaded = _load(config, set_ or [], options, method, feedback, sweep or [])
        result = _execute(loaded, out, jobs, cluster or loaded.cluster)
    _summarize_run(result, wide)


def _load(
    path: Path,
    sets: list[str],
    options: dict[str, Any],
    methods: list[str] | None,
    feedback: str | None,
    sweeps: list[str] = (),
) -> Any:
    """The config of `mwurl run CONFIG` with its command-line changes (on every point of a sweep)."""
    import dataclasses

    from mwurl_cli.config import select_methods
    from mwurl_cli.methods import spec_of
    from mwurl_cli.run.sweep import load_study, map_points

    cfg = load_study(path, sets, options, sweeps)
    base = select_methods(cfg, methods) if methods else cfg
    if feedback is not None:
        base = _with_feedback(base, feedback)
    if not cfg.points:
        return base

    def change(point: Any) -> Any:
        rated = feedback is not None and any(spec_of(n).rate_with for n in point.method_names)
        return _with_feedback(point, feedback) if rated else point

    kept = map_points(cfg, change, set(base.method_names) if methods else None)
    return dataclasses.replace(kept, methods=base.methods)


@app.command()
@_user_errors
def resume(
    folder: Annotated[Path, typer.Argument(help="The results folder of an interrupted run or a paused session.")],
    jobs: Annotated[
        int | None, typer.Option(help="Worker processes (default: all cores); never changes a result.")
    ] = None,
    cluster: ClusterOption = None,
    wide: WideOption = False,
) -> None:
    """Finish an interrupted run (or a paused human session) in its own folder, exactly as if it had never stopped.

    The folder is checked first, as mwurl check does (its owner, its config and mazes, every row); each unfinished
    run continues from its last checkpoint. The same as mwurl run --resume FOLDER.
    """
    _summarize_run(_execute(None, folder, jobs, cluster), wide)


def _summarize_run(result: Any, wide: bool) -> None:
    """The summary of a run (`runner.RunResult`): from its data in memory when every task ran here, else read back."""
    from mwurl_cli.analysis.compare import compare_runs, summarize_run

    run_dir = result.run_dir
    if result.data is not None:
        summary = _stoppable(_finished_line(run_dir), lambda: summarize_run(result.data))
    else:
        summary = _stoppable(_finished_line(run_dir), lambda: compare_runs([run_dir], run_dir, plots=False))
    _print_summary(summary.rows, _title(summary), wide)
    typer.echo(f"results: {run_dir}")


def _title(result: Any) -> str:
    """The summary table's title; a sweep's selection printed before it (which point won, by how much)."""
    for line in result.report:
        typer.echo(f"selected: {line}")
    if result.report:
        return "the selected points rerun on the test seeds: means over them, with 95% percentile-bootstrap intervals"
    return "means over seeds, with 95% percentile-bootstrap intervals"


def _with_feedback(cfg: Any, source: str) -> Any:
    """The config with every method that takes ratings rated by `source` (--feedback)."""
    import dataclasses

    from mwurl_cli.methods import REGISTRY, spec_of

    if source not in ("human", "oracle", "replay"):
        raise MwurlError(f"--feedback {source}: must be human, oracle or replay")
    rated = [n for n in cfg.method_names if spec_of(n).rate_with]
    if not rated:
        takes = ", ".join(name for name, spec in REGISTRY.items() if spec.rate_with)
        raise MwurlError(f"--feedback {source}: the config has no method that takes ratings ({takes})")
    methods = tuple((n, spec_of(n).rate_with(p, source) if n in rated else p) for n, p in cfg.methods)
    return dataclasses.replace(cfg, methods=methods)


def _is_session(cfg: Any) -> bool:
    """Whether a person rates some method of the config at this terminal."""
    from mwurl_cli.methods import spec_of

    return any(spec_of(name).person(params) for name, params in cfg.methods)


def _execute(cfg: Any, target: Path, jobs: int | None, cluster: str | None = None) -> Any:
    """Run a loaded config into a new folder under `target` (or resume the run in folder `target` when cfg is None)
    with a progress display; on Ctrl-C or SIGTERM say where the kept rows are and how to resume, and exit."""
    from mwurl_cli import signals
    from mwurl_cli.run.runner import Interrupted, plan_tasks, resumable, resume_experiment, run_experiment

    if jobs is not None and jobs < 1:
        raise MwurlError(f"--jobs {jobs}: must be at least 1")
    command = shlex.join(["mwurl", *sys.argv[1:]])
    loaded = cfg or resumable(target)[1]
    for warning in loaded.warnings if cfg is not None else ():
        typer.echo(f"warning: {warning}", err=True)
    from mwurl_cli.run.sweep import planned_work

    planned = plan_tasks(loaded)
    n_tasks, n_episodes = planned_work(loaded, planned)
    rater = None
    if _is_session(loaded):
        from mwurl_cli.face.session import terminal_rater

        rater = terminal_rater
    with (
        _progress(n_episodes, n_tasks, quiet=rater is not None) as progress,
        signals.on_urgent(lambda signum: signals.say(_NOTHING_WRITTEN)),
    ):

        def urgent(run_dir: Path, signum: int) -> None:
            progress.stop()
            signals.say(_interrupted_line(run_dir))

        try:
            if cfg is None:
                result, starts = resume_experiment(target, jobs, command, progress, rater, urgent, cluster)
                typer.echo(f"resumed {len(starts)} unfinished run(s) of {len(planned)}", err=True)
                return result
            return run_experiment(cfg, target, jobs, command, progress, rater, urgent, cluster)
        except signals.Stop as e:  # before a folder was made
            progress.stop()
            typer.echo(_NOTHING_WRITTEN, err=True)
            raise typer.Exit(signals.exit_code(e.signum)) from None
        except Interrupted as e:
            progress.stop()
            if e.paused:
                resume = f"mwurl resume {shlex.quote(str(e.run_dir))}"
                typer.echo(f"session saved in {e.run_dir}; continue it with: {resume}", err=True)
                raise typer.Exit(0) from None
            typer.echo(_interrupted_line(e.run_dir), err=True)
            raise typer.Exit(signals.exit_code(e.signum)) from None


_NOTHING_WRITTEN = "interrupted before the run started; nothing was written"


def _interrupted_line(run_dir: Path) -> str:
    return (
        f"interrupted: finished rows are kept in {run_dir} (manifest status: interrupted); "
        f"resume with: mwurl resume {shlex.quote(str(run_dir))}"
    )


def _stoppable(line: str, work: Callable[[], Any]) -> Any:
    """Work that writes no rows (a summary, figures): a signal stops it between steps (per figure), and the command
    exits with `line` as its one line."""
    from mwurl_cli import signals

    try:
        with signals.on_urgent(lambda signum: signals.say(line)):
            signals.check()
            return work()
    except (signals.Stop, KeyboardInterrupt) as e:
        typer.echo(line, err=True)
        raise typer.Exit(signals.exit_code(getattr(e, "signum", 2))) from None


def _finished_line(run_dir: Path) -> str:
    return (
        f"interrupted after the run: its rows are complete in {run_dir}; the summary and figures may be "
        f"missing: mwurl compare {shlex.quote(str(run_dir))} writes them"
    )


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
            help="With a config: the folder under which the run is made (default results). With several results "
            "folders: where the comparison goes (default results/compare-<timestamp>)."
        ),
    ] = None,
    format: Annotated[str, typer.Option("--format", help="Figure file format: png, svg or pdf.")] = "png",
    jobs: Annotated[int | None, typer.Option(help="Worker processes for a config (default: all cores).")] = None,
    cluster: ClusterOption = None,
    set_: SetOption = None,
    sweep: SweepOption = None,
    wide: WideOption = False,
) -> None:
    """Run every method of CONFIG on the same mazes and seeds (or load finished RESULTS_DIRs), then write
    summary.csv and plots/ with learning curves, exact values, final performance and per-method figures."""
    from mwurl_cli.analysis.compare import compare_runs
    from mwurl_cli.folder.results import create_run_dir

    if format not in ("png", "svg", "pdf"):
        raise MwurlError(f"--format {format}: must be png, svg or pdf")
    if len(targets) == 1 and targets[0].is_file():
        cfg = _load(targets[0], set_ or [], {}, None, None, sweep or [])
        dirs = [_execute(cfg, out or Path("results"), jobs, cluster or cfg.cluster).run_dir]
        out_dir = dirs[0]
    else:
        for t in targets:
            if not t.is_dir():
                raise MwurlError(
                    f"{t}: "
                    + ("no such file or folder" if not t.exists() else "give one config file, or results folders only")
                )
        if set_ or sweep:
            raise MwurlError("--set and --sweep apply to a config; results folders are compared as they were run")
        dirs = list(targets)
        out_dir = dirs[0] if len(dirs) == 1 and out is None else create_run_dir(out or Path("results"), "compare")
    line = _finished_line(out_dir) if len(targets) == 1 and targets[0].is_file() else _compare_line(out_dir)
    result = _stoppable(line, lambda: compare_runs(dirs, out_dir, format))
    for note in result.notes:
        typer.echo(f"note: {note}", err=True)
    _print_summary(result.rows, _title(result), wide)
    typer.echo(f"summary: {result.summary}")
    for path in result.figures:
        typer.echo(f"figure: {path}")


def _compare_line(out_dir: Path) -> str:
    return f"interrupted: no results folder was changed; summary and figures in {out_dir} may be incomplete"


@app.command()
@_user_errors
def export(
    folder: Annotated[Path, typer.Argument(help="A results folder (complete, or interrupted: its rows so far).")],
    format: Annotated[
        str,
        typer.Option(
            "--format",
            help="parquet (pip install 'mwurl\\[parquet]') or tensorboard (pip install 'mwurl\\[tensorboard]').",
        ),
    ] = "parquet",
    out: Annotated[Path | None, typer.Option(help="Where the files go (default FOLDER/FORMAT).")] = None,
) -> None:
    """Write FOLDER for other tools: every CSV as Parquet, or TensorBoard scalars.

    parquet: every CSV as a Parquet file typed as mwurl reads it (polars, pandas, DuckDB). tensorboard: one
    TensorBoard run per task with its evaluation points as scalars (tensorboard --logdir OUT). The folder is checked
    first, as mwurl compare checks it; no row changes."""
    from mwurl_cli.analysis.export import export_folder

    written, notes = export_folder(folder, out, format)
    for note in notes:
        typer.echo(f"note: {note}", err=True)
    if format == "tensorboard":
        where = out if out is not None else folder / format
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

    For a folder the exit code says what it found: 0 sound and complete, 1 unfinished but resumable (the resume command is printed), 2 damaged (the first bad file and line is printed)."""  # noqa: E501 - typer keeps a docstring's line breaks
    if target.is_dir():
        if set_ or sweep:
            raise MwurlError("--set and --sweep apply to a config; a results folder is checked as it was run")
        _check_folder(target)
        return
    from mwurl_cli.run.runner import check_config, plan_tasks

    cfg = _load(target, set_ or [], {}, None, None, sweep or [])
    mdps = check_config(cfg)
    for warning in dict.fromkeys([*cfg.warnings, *(w for p in cfg.points for w in p.config.warnings)]):
        typer.echo(f"warning: {warning}", err=True)
    if cfg.points:
        select = (cfg.sweep or {}).get("select")
        tests = f", then each method's best rerun on test seeds ({select['test_seeds']})" if select else ""
        typer.echo(f"sweep: {len(cfg.points)} points, {len(plan_tasks(cfg))} runs{tests}")
    typer.echo(
        f"ok: {target}: {len(cfg.mazes)} maze(s) x {len(cfg.methods)} method(s) x {len(cfg.seeds)} seed(s) = "
        f"{len(plan_tasks(cfg))} runs of {cfg.episodes} episodes; mazes: "
        + ", ".join(f"{m.name} ({m.n_states} states)" for m in mdps)
        if not cfg.points
        else f"ok: {target}: a sweep of {len(cfg.points)} points, {len(plan_tasks(cfg))} runs; mazes: "
        + ", ".join(f"{m.name} ({m.n_states} states)" for m in mdps)
    )


def _check_folder(run_dir: Path) -> None:
    from mwurl_cli.folder.audit import audit_folder

    found = audit_folder(run_dir)
    for note in found.notes:
        typer.echo(f"note: {note}", err=True)
    if found.complete:
        typer.echo(f"ok: {run_dir}: complete; {found.tasks} runs, every row accounted for")
        return
    started = sum(1 for k in found.restarts.values() if k > 0)
    typer.echo(
        f"incomplete: {run_dir}: {found.finished} of {found.tasks} runs finished (manifest status: "
        f"{found.status}); {started} of the others continue from a checkpoint, {len(found.restarts) - started} "
        f"start again; resume with: mwurl resume {shlex.quote(str(run_dir))}"
    )
    raise typer.Exit(1)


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
) -> None:
    """Draw MAZE; with --values also its exact optimal values and an optimal policy. A gym: environment is drawn
    from its map where it has one (FrozenLake, CliffWalking), else listed state by state (Taxi)."""
    import numpy as np
    from rich.console import Console

    from mwurl_cli.config import load_config
    from mwurl_cli.face.render import render_maze, render_policy, render_table
    from mwurl_cli.model.gym_import import is_gym, load_gym, parse_source, time_limit
    from mwurl_cli.model.maze import load_maze
    from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, greedy_policy, optimal_values

    console = Console()
    cfg = load_config(config) if config else None
    if is_gym(maze):
        source = parse_source(maze, "mwurl show")
        mdp = load_gym(source)
        default_horizon = time_limit(source, "mwurl show") or 200
    else:
        mdp = build_mdp(load_maze(maze), cfg.dynamics if cfg else Dynamics(), cfg.rewards if cfg else Rewards())
        default_horizon = 200
    starts = f"start {mdp.label(mdp.start)}" if len(mdp.start_states) == 1 else f"{len(mdp.start_states)} starts"
    facts = f"{mdp.n_states} states, {mdp.n_actions} actions ({', '.join(mdp.actions)}), {starts}"
    if mdp.maze is not None:
        facts = f"{mdp.maze.height}x{mdp.maze.width}, {facts}"
    if not values:
        if mdp.maze is not None:
            console.print(render_maze(mdp.maze))
        else:
            console.print(render_table(mdp, np.zeros(mdp.n_states), np.ones((mdp.n_states, mdp.n_actions))))
        console.print(f"{mdp.name}: {facts}")
        return
    gamma, horizon = (cfg.gamma, cfg.max_steps) if cfg else (1.0, default_horizon)
    v, q = optimal_values(mdp, gamma, horizon)
    console.print(render_policy(mdp, v, greedy_policy(q)))
    console.print(f"{mdp.name}: {facts}")
    console.print(
        f"optimal value from the start {mdp.from_start(v):.6g} (gamma {gamma:g}, horizon {horizon}); "
        "arrows: a best first action, + where several tie; red = low value, green = high"
    )


@app.command()
def methods() -> None:
    """List the methods with their parameters, defaults and accepted values."""
    import yaml
    from rich.console import Console
    from rich.table import Table

    from mwurl_cli.config import to_plain
    from mwurl_cli.methods import REGISTRY
    from mwurl_cli.params import fields_of

    def shown(value: Any) -> str:
        return (
            yaml.safe_dump(to_plain(value), default_flow_style=True, width=10_000, sort_keys=False)
            .strip()
            .removesuffix("...")
            .strip()
        )

    console = Console()
    for spec in REGISTRY.values():
        table = Table(title=f"{spec.name} — {spec.summary}", title_justify="left", show_lines=False)
        for col in ("parameter", "default", "accepts", "meaning"):
            table.add_column(col, overflow="fold")
        for name, f in fields_of(spec.params).items():
            table.add_row(name, shown(f.default), f.metadata["check"].describe(), f.metadata["doc"])
        console.print(table)


class _Plain:
    """Progress as plain lines, for output that is not a terminal."""

    def __init__(self, n_tasks: int):
        self.n_tasks, self.done = n_tasks, 0

    def __call__(self, task: Any, kind: str, n: int) -> None:
        if kind == "done":
            self.done += 1
            typer.echo(f"[{self.done}/{self.n_tasks}] {task.label} done", err=True)

    def stop(self) -> None:
        pass


class _Bar:
    """A rich progress bar over all episodes of the run."""

    def __init__(self, total: int, n_tasks: int):
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.n_tasks, self.done = n_tasks, 0
        self.bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("episodes"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            transient=False,
        )
        self.id = self.bar.add_task(f"0/{n_tasks} runs", total=total)

    def __call__(self, task: Any, kind: str, n: int) -> None:
        if kind == "episodes":
            self.bar.advance(self.id, n)
        elif kind == "done":
            self.done += 1
            self.bar.update(self.id, description=f"{self.done}/{self.n_tasks} runs")

    def stop(self) -> None:
        self.bar.stop()


class _Quiet(_Plain):
    """No progress display: a person is answering questions on this terminal."""

    def __call__(self, task: Any, kind: str, n: int) -> None:
        pass


class _progress:
    """Context manager choosing a rich bar on a terminal, plain lines otherwise, nothing during a session."""

    def __init__(self, total: int, n_tasks: int, quiet: bool = False):
        self.reporter: _Bar | _Plain = (
            _Quiet(n_tasks) if quiet else _Bar(total, n_tasks) if sys.stderr.isatty() else _Plain(n_tasks)
        )

    def __enter__(self) -> _Bar | _Plain:
        if isinstance(self.reporter, _Bar):
            self.reporter.bar.start()
        return self.reporter

    def __exit__(self, *exc: object) -> None:
        self.reporter.stop()


#: The summary table's columns, most important first: (header, row key marked * where best, higher is better).
SUMMARY_COLUMNS = (
    ("maze", None, False),
    ("method", None, False),
    ("deployed", "value", True),
    ("optimal", None, False),
    ("gap", "gap", False),
    ("success", "success", True),
    ("behaviour", "behaviour_value", True),
    ("stationary", None, False),
    ("final return", "final_return", True),
    ("95% CI", None, False),
    ("seeds", None, False),
    ("gap/first", None, False),
    ("to 5%", "episodes_to_5pct", False),
    ("IQM", "final_return_iqm", True),
    ("p vs best", None, False),
    ("steps/s", "steps_per_second", True),
    ("time s", None, False),
)


def _print_summary(rows: list[dict[str, Any]], title: str, wide: bool = False) -> None:
    """The summary table: per maze and method, the best of each column marked with *; on a terminal only the
    columns that fit its width, most important first (never a cut number), and a line naming the others."""
    import textwrap

    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    cells = _summary_cells(rows)
    widths = [max([len(h), *(len(r[i][0]) for r in cells)]) for i, (h, _, _) in enumerate(SUMMARY_COLUMNS)]
    tty = sys.stdout.isatty()
    width = Console().width if tty else 10_000
    shown = len(SUMMARY_COLUMNS) if wide or not tty else 2
    while shown < len(SUMMARY_COLUMNS) and sum(w + 3 for w in widths[: shown + 1]) + 1 <= width:
        shown += 1
    table = Table(title=title, title_justify="left")
    for header, _, _ in SUMMARY_COLUMNS[:shown]:
        table.add_column(header, justify="left" if header in ("maze", "method") else "right", no_wrap=True)
    for row in cells:
        table.add_row(*(Text(text, style="bold" if best else "") for text, best in row[:shown]))
    console = Console(width=max(width, sum(w + 3 for w in widths[:shown]) + 1)) if tty else Console(width=10_000)
    console.print(table)
    wrap = (lambda t: textwrap.fill(t, width)) if tty else (lambda t: t)
    if shown < len(SUMMARY_COLUMNS):
        rest = ", ".join(h for h, _, _ in SUMMARY_COLUMNS[shown:])
        typer.echo(wrap(f"not shown at this width: {rest} (all of them in summary.csv; --wide prints every column)"))
    typer.echo(
        wrap(
            "deployed (value), gap, success: exact, of the policy the method deploys, at the last evaluation "
            "point; behaviour: the value of what it does while learning (exploration, sampling, rounds), exact, "
            "or estimated ± its standard error; optimal: the "
            "best over all policies, which may act differently as the end nears; stationary: the value of "
            "the greedy policy of Q*, what a stationary learner can reach; final return: "
            "mean over seeds of the last 10% of episodes, with its 95% bootstrap interval; to 5%: median "
            "episodes until the gap is within 5% of |optimal|; p vs best: two-sided Mann-Whitney U on the "
            "seeds' final returns; * marks the best of a column"
        )
    )


def _summary_cells(rows: list[dict[str, Any]]) -> list[list[tuple[str, bool]]]:
    """Each row of the summary as (text, best of its maze) per column of SUMMARY_COLUMNS."""
    import math

    def fmt(x: float, digits: int = 4) -> str:
        return "never" if math.isinf(x) else "-" if math.isnan(x) else f"{x:.{digits}g}"

    out = []
    for maze in dict.fromkeys(r["maze"] for r in rows):
        group = [r for r in rows if r["maze"] == maze]
        winners = {}
        for _, key, high in SUMMARY_COLUMNS:
            vals = [r[key] for r in group if key and math.isfinite(r[key])]
            if key and len(group) > 1 and vals:
                target = max(vals) if high else min(vals)
                winners[key] = {r["method"] for r in group if r[key] == target}
        for r in group:
            reach = fmt(r["episodes_to_5pct"]) + (
                "" if r["reached_5pct"] == r["seeds"] else f" ({r['reached_5pct']}/{r['seeds']})"
            )
            ci = (
                "no interval (1 seed)"
                if math.isnan(r["final_return_lo"])
                else f"[{fmt(r['final_return_lo'])}, {fmt(r['final_return_hi'])}]"
            )
            texts = [
                maze,
                r["method"],
                fmt(r["value"]),
                fmt(r["optimal"]),
                fmt(r["gap"]),
                f"{r['success']:.3f}",
                fmt(r["behaviour_value"]) + (f" ±{r['behaviour_se']:.2g}" if math.isfinite(r["behaviour_se"]) else ""),
                fmt(r["stationary"]),
                fmt(r["final_return"]),
                ci,
                str(r["seeds"]),
                f"{100 * r['gap_vs_first']:.1f}%",
                reach,
                fmt(r["final_return_iqm"]),
                "best" if r["best"] else fmt(r["p_vs_best"], 2),
                fmt(r["steps_per_second"], 3),
                fmt(r["wall_seconds"], 3),
            ]
            best = [bool(key) and r["method"] in winners.get(key, ()) for _, key, _ in SUMMARY_COLUMNS]
            out.append([(t + ("*" if b else ""), b) for t, b in zip(texts, best, strict=True)])
    return out
