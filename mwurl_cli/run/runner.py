"""Runs and resumes: a config's tasks into a new results folder, or an interrupted folder's unfinished tasks.

The parts: `plan` (what the config asks for), `task_loop` (one task as events), `executors` (where tasks run),
`writer` (the one writer of a folder), `integrity` (what a folder must hold), `signals` (stopping cleanly).
"""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mwurl_cli import __version__, signals
from mwurl_cli.config import Config, config_to_dict
from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.integrity import (
    FORMAT,
    FolderLock,
    check_identity,
    check_manifest,
    folder_identity,
    inspect_rows,
    keep_rows,
    leftovers,
    manifest_path,
)
from mwurl_cli.folder.results import (
    CHECKPOINTS,
    EPISODES_CSV,
    EVALS_CSV,
    LazyCsvs,
    RunData,
    copy_mazes,
    read_csv,
    read_manifest,
    sort_blocks,
    sort_rows,
    write_config,
    write_manifest,
)
from mwurl_cli.methods import column_kinds
from mwurl_cli.methods.feedback import SessionPaused
from mwurl_cli.model.gym_import import check_environments, environments_of, write_maps
from mwurl_cli.model.mdp import TabularMDP
from mwurl_cli.run.cluster import ClusterLost
from mwurl_cli.run.executors import Executor, executor
from mwurl_cli.run.plan import Task, check_config, config_of, eval_points, load_run_config, plan_tasks, task_key
from mwurl_cli.run.sweep import report, selection, with_tests, write_points
from mwurl_cli.run.task_loop import Rater
from mwurl_cli.run.writer import FolderWriter, Progress

__all__ = [
    "Interrupted",
    "RunResult",
    "check_config",
    "eval_points",
    "load_run_config",
    "plan_tasks",
    "resumable",
    "resume_experiment",
    "run_experiment",
]


class Interrupted(Exception):
    """The run was stopped by Ctrl-C or SIGTERM (signum 2, 15), or a person paused the session (signum None);
    finished rows are on disk and the manifest says so."""

    def __init__(self, run_dir: Path, signum: int | None):
        super().__init__(f"interrupted; finished rows are in {run_dir}")
        self.run_dir, self.signum = run_dir, signum

    @property
    def paused(self) -> bool:
        return self.signum is None


@dataclass
class RunResult:
    """Where a finished run is, and what its tasks took."""

    run_dir: Path
    timings: dict[str, dict[str, float]]
    #: The folder's data as `results.load_run` would read it, when every task ran whole in this command (its summary
    #: needs no reading back); None after a resume.
    data: RunData | None = None


#: Called by a second signal, which ends the process at once, after the folder was marked interrupted.
Urgent = Callable[[Path, int], None]


def run_experiment(
    config: Config,
    out: Path = Path("results"),
    jobs: int | None = None,
    command: str = "",
    progress: Progress | None = None,
    rater: Rater | None = None,
    urgent: Urgent | None = None,
    cluster: str | None = None,
) -> RunResult:
    """Run every task of the config into a new results folder (on a Dask cluster with `cluster`, see `cluster`);
    returns the folder.

    `progress(task, kind, n)` is called with kind "episodes" (n episodes finished) and "done". The folder is made
    under a temporary name and appears whole (config, mazes, manifest, owner lock), so it is either not there or
    resumable.
    """
    mdps = check_config(config)
    signals.check()
    data = config_to_dict(config)
    tmp = Path(out) / f".{config.name}.{os.getpid()}.partial"
    with signals.on_urgent(lambda signum: shutil.rmtree(tmp, ignore_errors=True)):
        lock, manifest = _make_folder(tmp, config, data, command, mdps)
        run_dir = place_run_dir(Path(out), config.name, tmp)
        lock.moved_to(run_dir)
    try:
        counts = {t.label: {} for t in plan_tasks(config)}
        hashes: dict[str, dict[str, Any]] = {t.label: {} for t in plan_tasks(config)}
        writer = FolderWriter(run_dir, manifest, counts, hashes, progress, _prefix(config))
        return _execute(config, writer, {t: None for t in plan_tasks(config)}, jobs, rater, urgent, cluster)
    finally:
        lock.release()


def _prefix(config: Config) -> tuple[str, ...]:
    return ("point",) if config.points else ()


def _make_folder(
    tmp: Path, config: Config, data: dict[str, Any], command: str, mdps: list[TabularMDP]
) -> tuple[FolderLock, dict[str, Any]]:
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
    except OSError as e:
        raise MwurlError(f"{tmp.parent}: cannot create the results folder ({e.strerror or e})") from None
    lock = FolderLock(tmp, command).acquire()
    write_config(tmp, data)
    every = [config, *(p.config for p in config.points)]
    copy_mazes(tmp, list(dict.fromkeys(m for c in every for m in c.mazes if isinstance(m, Path))))
    if config.points:
        write_points(tmp, config)
    write_maps(tmp, [m for m in mdps if m.source is not None])
    manifest: dict[str, Any] = {
        "format": FORMAT,
        "version": __version__,
        "command": command,
        "seeds": list(config.seeds),
        "status": "running",
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "identity": folder_identity(tmp, data),
        "files": {},
        "tasks": {},
    }
    if environments := environments_of(mdps):
        manifest["environments"] = environments
    write_manifest(tmp, manifest)
    return lock, manifest


def resume_experiment(
    run_dir: Path,
    jobs: int | None = None,
    command: str = "",
    progress: Progress | None = None,
    rater: Rater | None = None,
    urgent: Urgent | None = None,
    cluster: str | None = None,
) -> tuple[RunResult, dict[Task, int]]:
    """Finish an interrupted run in its own folder: the tasks not done, each from its last checkpoint.

    The folder is checked first (its owner, config and mazes against their hashes, every kept row against the
    counts the manifest and checkpoints record); rows written after a task's checkpoint, and a last row cut short
    by a kill, are dropped, so every row ends up on disk exactly once and equal to the row of a run that was
    never interrupted. Returns the result and, per task resumed, the episodes it started from.
    """
    with FolderLock(Path(run_dir), command):
        manifest, config = resumable(run_dir)
        folder = inspect_rows(run_dir, config, manifest)
        for name in folder.files:
            keep_rows(run_dir / name, folder.keep.get(name, {}), folder.finished)
        for path in leftovers(run_dir):
            path.unlink(missing_ok=True)
        starts = {t: ((c.episodes, c.state) if c else None) for t, c in folder.starts.items()}
        counts = {t.label: dict(c.rows) if c else {} for t, c in folder.starts.items()}
        hashes = {t.label: folder.hashes_of(t) if c else {} for t, c in folder.starts.items()}
        manifest.setdefault("resumed", []).append({"at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": command})
        manifest["status"] = "running"
        write_manifest(run_dir, manifest)
        writer = FolderWriter(run_dir, manifest, counts, hashes, progress, _prefix(config))
        result = _execute(config, writer, starts, jobs, rater, urgent, cluster)
    return result, {t: (s[0] if s else 0) for t, s in starts.items()}


def resumable(run_dir: Path) -> tuple[dict[str, Any], Config]:
    """The manifest and config of a folder that can be resumed: not complete, its manifest of the right shape, its
    config and mazes as they were when the run started, its config still valid; else one MwurlError."""
    manifest = check_manifest(manifest_path(run_dir), read_manifest(run_dir))
    if manifest["status"] == "complete":
        raise MwurlError(f"{run_dir}: the run is already complete; nothing to resume")
    check_identity(run_dir, manifest["identity"])
    config = load_run_config(run_dir, manifest.get("selection"))
    check_environments(run_dir, manifest.get("environments", {}), environments_of(check_config(config)))
    return manifest, config


def _execute(
    config: Config,
    writer: FolderWriter,
    starts: dict[Task, tuple[int, bytes] | None],
    jobs: int | None,
    rater: Rater | None = None,
    urgent: Urgent | None = None,
    cluster: str | None = None,
) -> RunResult:
    """Run the given tasks into the writer's folder (here, in local workers, or on `cluster`); rows are written in
    this process only, checkpoints after the rows they cover.

    A signal stops the work between kernel calls (see `signals`); a second one marks the manifest interrupted,
    ends the workers and exits at once. A disk that fills or a folder that cannot be written stops the run the
    same way, with one MwurlError."""
    run_dir, manifest, started = writer.run_dir, writer.manifest, time.perf_counter()

    def stop_now(signum: int) -> None:
        writer.close()
        _finish(manifest, run_dir, "interrupted", started)
        if urgent:
            urgent(run_dir, signum)

    with signals.on_urgent(stop_now):
        try:
            config = _stages(config, writer, starts, jobs, rater, cluster)
            writer.close()
            data = _complete(config, writer, starts, started)
        except (KeyboardInterrupt, signals.Stop, SessionPaused) as e:
            writer.close()
            _finish(manifest, run_dir, "interrupted", started)
            signum = None if isinstance(e, SessionPaused) else getattr(e, "signum", signal.SIGINT)
            raise Interrupted(run_dir, signum) from None
        except ClusterLost as e:
            writer.close()
            _finish(manifest, run_dir, "interrupted", started)
            raise MwurlError(
                f"{e}; the run stopped with its rows kept: resume with: mwurl resume {shlex.quote(str(run_dir))} "
                "--cluster ADDRESS (or here, without --cluster)"
            ) from None
        except OSError as e:
            writer.close()
            try:
                _finish(manifest, run_dir, "interrupted", started)
            except OSError:
                pass
            raise MwurlError(
                f"{e.filename or run_dir}: cannot write ({e.strerror or e}); the run stopped with its rows kept: make "
                f"room or fix the folder, then resume with: mwurl resume {shlex.quote(str(run_dir))}"
            ) from None
        except BaseException:
            writer.close()
            _finish(manifest, run_dir, "failed", started)
            raise
    return RunResult(run_dir, manifest["tasks"], data)


def _stages(
    config: Config,
    writer: FolderWriter,
    starts: dict[Task, tuple[int, bytes] | None],
    jobs: int | None,
    rater: Rater | None,
    cluster: str | None,
) -> Config:
    """The tasks, each sent with its sweep point's config alone, then a sweep's test stage (on the same cluster);
    the config with its test points."""
    tasks = list(starts)
    where = executor(jobs, len(tasks), rater, cluster)
    try:
        where.run([(config_of(config, t), t, starts[t]) for t in tasks], lambda i, e: writer.handle(tasks[i], e))
        return _test_runs(config, writer, starts, jobs, rater, where if cluster else None)
    finally:
        where.close()


def _complete(config: Config, writer: FolderWriter, starts: dict[Task, Any], started: float) -> RunData | None:
    """After the last task: the files in plan order, the manifest complete; the run's data in memory when every
    task ran whole in this command."""
    run_dir, manifest = writer.run_dir, writer.manifest
    whole = set(starts) == set(plan_tasks(config)) and all(s is None for s in starts.values())
    # A file whose rows all came here in plan order (one worker, a fresh run) is already sorted; one whose rows all
    # came here is sorted from where each append went.
    if whole:
        for name in writer.unordered(plan_tasks(config)):
            sort_blocks(run_dir / name, writer.in_order(name, plan_tasks(config)))
    _tidy(config, run_dir, [] if whole else list(manifest["files"]))
    _finish(manifest, run_dir, "complete", started)
    return _in_memory(config, writer) if whole else None


def _test_runs(
    config: Config,
    writer: FolderWriter,
    starts: dict[Task, Any],
    jobs: int | None,
    rater: Rater | None,
    cluster: Executor | None,
) -> Config:
    """After a sweep's tuning: select each method's best point and run it on the test seeds (on the tuning's
    `cluster`, where it ran on one); the config with the test points (the config itself where there is nothing to
    select, or it was selected before)."""
    tests = _select_points(config, writer)
    if tests is None:
        return config
    tasks = [t for t in plan_tasks(tests) if t.point >= len(config.points)]
    starts.update({t: None for t in tasks})
    for t in tasks:
        writer.counts[t.label], writer.hashes[t.label] = {}, {}
    where = cluster or executor(jobs, len(tasks), rater)
    where.run([(config_of(tests, t), t, None) for t in tasks], lambda i, e: writer.handle(tasks[i], e))
    return tests


def _select_points(config: Config, writer: FolderWriter) -> Config | None:
    """After a sweep's tuning points, once: each method's best point (recorded in the manifest, with the report)
    and the config with its test points; None where there is nothing to select or it was selected before."""
    if not config.points or not (config.sweep or {}).get("select") or "selection" in writer.manifest:
        return None
    for log in writer.logs.values():
        log.sync()
    chosen = selection(config, read_csv(writer.run_dir / EVALS_CSV, kinds=column_kinds().get(EVALS_CSV)))
    tests = with_tests(config, chosen)
    writer.manifest["selection"] = chosen
    writer.manifest["report"] = report(tests, chosen)
    write_points(writer.run_dir, tests)
    write_manifest(writer.run_dir, writer.manifest)
    return tests


def _in_memory(config: Config, writer: FolderWriter) -> RunData | None:
    tables = writer.tables(plan_tasks(config))
    if tables is None:
        return None
    extras = {n: writer.run_dir / n for n in writer.manifest["files"] if n not in (EPISODES_CSV, EVALS_CSV)}
    return RunData(
        writer.run_dir,
        config_to_dict(config),
        writer.manifest,
        tables[EPISODES_CSV],
        tables[EVALS_CSV],
        LazyCsvs(extras, column_kinds()),
    )


def _tidy(config: Config, run_dir: Path, names: list[str]) -> None:
    """After the last task: the rows of the files `names` in plan order, no leftover files, no empty checkpoints
    folder."""
    order = {task_key(t): i for i, t in enumerate(plan_tasks(config))}
    sort_rows(run_dir, order, names)
    for path in leftovers(run_dir):
        path.unlink(missing_ok=True)
    if (run_dir / CHECKPOINTS).is_dir() and not any((run_dir / CHECKPOINTS).iterdir()):
        (run_dir / CHECKPOINTS).rmdir()


def place_run_dir(base: Path, name: str, tmp: Path, now: float | None = None) -> Path:
    """Rename the filled folder `tmp` to ``base/<name>-<YYYYmmdd-HHMMSS>`` (a suffix -2, -3, ... keeps it from
    replacing another)."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    for i in range(1, 1000):
        path = base / (f"{name}-{stamp}" if i == 1 else f"{name}-{stamp}-{i}")
        if path.exists():
            continue
        try:
            os.rename(tmp, path)
            return path
        except OSError:
            continue
    raise MwurlError(f"{base}: too many results folders named {name}-{stamp}")  # pragma: no cover


def _finish(manifest: dict[str, Any], run_dir: Path, status: str, started: float) -> None:
    manifest.update(
        status=status,
        finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        wall_seconds=round(time.perf_counter() - started, 3),
    )
    write_manifest(run_dir, manifest)
