"""A run or a resume as a person sees it: the progress display, the one line a stop prints (and its exit code), and
the summary at the end."""

from __future__ import annotations

import shlex
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer

from mwurl_cli import signals
from mwurl_cli.config.load import Config
from mwurl_cli.face.display import Display
from mwurl_cli.face.table import print_claims, print_tables
from mwurl_cli.run.runner import Interrupted, Paused, RunOptions, RunResult, resume_experiment, run_experiment
from mwurl_cli.trace import moment

NOTHING_WRITTEN = "interrupted before the run started; nothing was written"


def execute(
    config: Config | None,
    target: Path,
    jobs: int | None = None,
    cluster: str | None = None,
    overrides: dict[str, Any] | None = None,
) -> RunResult:
    """Run a loaded config into a new folder under `target` (or resume the run in folder `target` when config is
    None) with a progress display; on Ctrl-C or SIGTERM say where the kept rows are and how to resume, and exit."""
    from mwurl_cli.face.session import terminal_rater

    for warning in config.warnings if config is not None else ():
        typer.echo(f"warning: {warning}", err=True)
    display = Display()

    def urgent(run_dir: Path, signum: int) -> None:
        try:
            display.stop()  # the signal may have come in the middle of drawing it
        finally:
            signals.say(interrupted_line(run_dir))

    options = RunOptions(
        jobs=jobs,
        cluster=cluster,
        command=shlex.join(["mwurl", *sys.argv[1:]]),
        progress=display,
        rater=terminal_rater,
        urgent=urgent,
        overrides=overrides or {},
        announce=announce,
    )
    with signals.on_urgent(lambda signum: signals.say(NOTHING_WRITTEN)), signals.saying(NOTHING_WRITTEN):
        try:
            if config is None:
                result = resume_experiment(target, options)
                display.stop()
                typer.echo(f"resumed {len(result.starts)} unfinished run(s)", err=True)
                return result
            result = run_experiment(config, target, options)
            display.stop()
            return result
        except signals.Stop as e:  # before a folder was made
            display.stop()
            typer.echo(NOTHING_WRITTEN, err=True)
            raise typer.Exit(signals.exit_code(e.signum)) from None
        except Paused as e:
            display.stop()
            typer.echo(
                f"session saved in {e.run_dir}; continue it with: mwurl resume {shlex.quote(str(e.run_dir))}", err=True
            )
            raise typer.Exit(0) from None
        except Interrupted as e:
            display.stop()
            typer.echo(interrupted_line(e.run_dir), err=True)
            raise typer.Exit(signals.exit_code(e.signum)) from None
        except BaseException:
            display.stop()
            raise


def announce(where: dict[str, Any]) -> None:
    """Where a cluster's tasks run: its scheduler, workers and dashboard (what a Dask user looks at first)."""
    if where.get("kind") == "dask":
        typer.echo(
            f"cluster: scheduler {where['scheduler']}, {where['workers']} worker(s); dashboard {where['dashboard']}",
            err=True,
        )


def interrupted_line(run_dir: Path) -> str:
    return (
        f"interrupted: finished rows are kept in {run_dir} (manifest status: interrupted); "
        f"resume with: mwurl resume {shlex.quote(str(run_dir))}"
    )


def finished_line(run_dir: Path) -> str:
    return (
        f"interrupted after the run: its rows are complete in {run_dir}; the summary and figures may be "
        f"missing: mwurl compare {shlex.quote(str(run_dir))} writes them"
    )


def stoppable(line: str, work: Callable[[], Any]) -> Any:
    """Work that writes no rows (a summary, figures): a signal stops it between steps (per figure), and the command
    exits with `line` as its one line."""
    try:
        with signals.on_urgent(lambda signum: signals.say(line)), signals.saying(line):
            signals.check()
            return work()
    except (signals.Stop, KeyboardInterrupt) as e:
        typer.echo(line, err=True)
        raise typer.Exit(signals.exit_code(getattr(e, "signum", 2))) from None


def summarize(result: RunResult, wide: bool = False, quiet: bool = False) -> None:
    """The summary of a run, read back from its folder as `mwurl compare` reads it."""
    from mwurl_cli.analysis.compare import compare_runs

    run_dir = result.run_dir
    moment("summary")
    with signals.saying(finished_line(run_dir)):
        summary = stoppable(
            finished_line(run_dir), lambda: compare_runs([run_dir], run_dir, figures=False, audit=False)
        )
        print_tables(summary, title(summary), wide, quiet)
        print_claims(summary.claims)
        typer.echo(f"results: {run_dir}")


def title(result: Any) -> str:
    """The summary table's title; a sweep's selection printed before it (which point won, by how much)."""
    for line in result.report:
        typer.echo(f"selected: {line}")
    if result.report:
        return "the selected points rerun on the test seeds: means over them, with 95% percentile-bootstrap intervals"
    return "means over seeds, with 95% percentile-bootstrap intervals"
