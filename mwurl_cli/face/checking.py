"""`mwurl check`: a config validated without running, or a results folder checked as resume and compare check it."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Any

import typer

from mwurl_cli.config.changes import Changes, load_changed
from mwurl_cli.config.plan import check_config, make_plan
from mwurl_cli.folder.audit import audit_folder


def check_config_file(path: Path, sets: tuple[str, ...] = (), sweeps: tuple[str, ...] = ()) -> None:
    """Everything a run would refuse, and one line of what it would do."""
    cfg = load_changed(path, Changes(sets, sweeps))
    mdps = check_config(cfg)
    runs = len(make_plan(cfg).tasks)
    for warning in dict.fromkeys([*cfg.warnings, *(w for p in cfg.points for w in p.config.warnings)]):
        typer.echo(f"warning: {warning}", err=True)
    mazes = _mazes_line(cfg, mdps)
    if not cfg.points:
        typer.echo(
            f"ok: {path}: {len(cfg.mazes)} maze(s) x {len(cfg.methods)} method(s) x {len(cfg.seeds)} seed(s) = "
            f"{runs} runs of {cfg.episodes} episodes; mazes: {mazes}"
        )
        return
    select = (cfg.sweep or {}).get("select")
    tests = f", then each method's best rerun on test seeds ({select['test_seeds']})" if select else ""
    typer.echo(f"sweep: {len(cfg.points)} points, {runs} runs{tests}")
    typer.echo(f"ok: {path}: a sweep of {len(cfg.points)} points, {runs} runs; mazes: {mazes}")


def _mazes_line(cfg: Any, mdps: list[Any]) -> str:
    """Each maze and its states; for a suite, how many mazes it makes and reads, of what kind, and their sizes."""
    if not cfg.suite or len(mdps) <= 6:
        return ", ".join(f"{m.name} ({m.n_states} states)" for m in mdps)
    from mwurl_cli.config.suite import described

    states = sorted(m.n_states for m in mdps)
    span = f"{states[0]}" if states[0] == states[-1] else f"{states[0]}-{states[-1]}"
    return f"{described(cfg.maze_entries)}, {span} states each; {mdps[0].name} ... {mdps[-1].name}"


def check_folder(run_dir: Path) -> int:
    """Print what the folder holds; returns the exit code: 0 sound and complete, 1 resumable (2: a MwurlError)."""
    found = audit_folder(run_dir)
    for note in found.notes:
        typer.echo(f"note: {note}", err=True)
    if found.complete:
        typer.echo(f"ok: {run_dir}: complete; {found.tasks} runs, every row accounted for")
        return 0
    started = sum(1 for k in found.restarts.values() if k > 0)
    typer.echo(
        f"incomplete: {run_dir}: {found.finished} of {found.tasks} runs finished (manifest status: "
        f"{found.status}); {started} of the others continue from a checkpoint, {len(found.restarts) - started} "
        f"start again; resume with: mwurl resume {shlex.quote(str(run_dir))}"
    )
    return 1
