"""Runs and resumes: a config's plan into a new results folder, or an interrupted folder's unfinished tasks.

The parts: `config.plan` (what the config asks for, resolved once), `task_loop` (one task as events), `executors`
(where tasks run), `writer` (the one writer of a folder), `folder.audit` (what a folder must hold before it is
trusted), `signals` (stopping cleanly). Everything that can be refused is checked before a folder exists: the config
and its models, the plan's size, the cluster's address, the room for the folder's first files.
"""

from __future__ import annotations

import errno
import os
import shlex
import shutil
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mwurl_cli import __version__, signals
from mwurl_cli.config.load import Config, config_to_dict
from mwurl_cli.config.plan import Plan, Task, check_config, make_plan
from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.audit import Opened, open_folder
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.folder.journal import JOURNAL, JournalWriter, cut_to, first_link, journal_of_tasks
from mwurl_cli.folder.layout import CHECKPOINTS, EVALS_CSV
from mwurl_cli.folder.lock import FolderLock
from mwurl_cli.folder.manifest import FORMAT, folder_identity, write_manifest
from mwurl_cli.folder.results import (
    RESERVE_BYTES,
    copy_mazes,
    file_sizes,
    make_reserve,
    place_folder,
    release_reserve,
    write_config,
)
from mwurl_cli.folder.rows import FolderRows, inspect_rows, keep_rows, leftovers, sort_rows
from mwurl_cli.methods import column_kinds
from mwurl_cli.methods.feedback import SessionPaused
from mwurl_cli.model.gym_import import environments_of, write_maps
from mwurl_cli.model.mdp import TabularMDP
from mwurl_cli.run.cluster import ClusterLost
from mwurl_cli.run.executors import Executor, choose_executor
from mwurl_cli.run.observers import Observer, Progress, Shown
from mwurl_cli.run.record import ProgressRecord
from mwurl_cli.run.selection import report, selection, write_points
from mwurl_cli.run.task_loop import Pace, Rater
from mwurl_cli.run.writer import FolderWriter
from mwurl_cli.trace import moment


class Interrupted(Exception):
    """The run was stopped by Ctrl-C or SIGTERM (signum 2, 15); finished rows are on disk and the manifest says so."""

    def __init__(self, run_dir: Path, signum: int):
        super().__init__(f"interrupted; finished rows are in {run_dir}")
        self.run_dir, self.signum = run_dir, signum


class Paused(Exception):
    """A person paused the rating session (q or Ctrl-D): it is saved, and `mwurl resume` goes on from there."""

    def __init__(self, run_dir: Path):
        super().__init__(f"session saved in {run_dir}")
        self.run_dir = run_dir


#: Called by a second signal, which ends the process at once, after the folder was marked interrupted.
Urgent = Callable[[Path, int], None]


@dataclass(frozen=True)
class RunOptions:
    """How a run runs, never what it computes: where its tasks go, what it reports, who rates."""

    jobs: int | None = None  # worker processes on this machine (default: one per core)
    cluster: str | None = None  # a Dask cluster's address (see `cluster`); wins over jobs
    command: str = ""  # the command line, for the manifest and the folder's lock
    progress: Progress | None = None
    rater: Rater | None = None  # the rater of a task a person rates (the terminal's)
    urgent: Urgent | None = None
    overrides: dict[str, Any] = field(default_factory=dict)  # --set, --sweep and the like, for the manifest
    announce: Callable[[dict[str, Any]], None] | None = None  # told where the tasks run, once connected
    pace: Pace = Pace()  # how often a task checkpoints and how long its calls are (see `task_loop.Pace`)


@dataclass
class RunResult:
    """Where a finished run is; for a resume, where its tasks started from."""

    run_dir: Path
    #: Per task resumed, the episodes it started from (a resume only).
    starts: dict[Task, int] = field(default_factory=dict)


def run_experiment(config: Config, out: Path = Path("results"), options: RunOptions = RunOptions()) -> RunResult:
    """Run every task of the config into a new results folder under `out`.

    The folder is made under a temporary name and appears whole (config, mazes, manifest, owner lock), so it is
    either not there or resumable; nothing is made before the config, its models, the plan, the cluster and the room
    on the disk have been checked."""
    mdps = check_config(config)
    plan = make_plan(config)
    executor = choose_executor(options, plan)
    try:
        _connect(executor, options)
        data = config_to_dict(config)
        tmp = Path(out) / f".{config.name}.{os.getpid()}.partial"
        with signals.on_urgent(lambda signum: shutil.rmtree(tmp, ignore_errors=True)):
            lock, manifest = _make_folder(tmp, plan, data, options, mdps, executor)
            try:
                run_dir = place_folder(Path(out), config.name, tmp)
            except MwurlError:
                lock.release()
                shutil.rmtree(tmp, ignore_errors=True)  # nothing left behind
                raise
            lock.moved_to(run_dir)
        moment("folder made")
        try:
            journal = JournalWriter(run_dir, manifest["journal"]["link"])
            writer = FolderWriter(run_dir, manifest, plan, ({}, {}), journal, _observers(run_dir, options))
            return _run_and_record(plan, writer, {t: None for t in plan.tasks}, executor, options, lock)
        finally:
            lock.release()
    finally:
        executor.close()


def _observers(run_dir: Path, options: RunOptions) -> list[Observer]:
    """Who watches the writer: the folder's progress record, and the display if there is one."""
    observers: list[Observer] = [ProgressRecord(run_dir, options.command)]
    return observers + ([Shown(options.progress)] if options.progress is not None else [])


def _connect(executor: Executor, options: RunOptions) -> None:
    executor.connect()
    signals.check()
    if options.announce:
        options.announce(executor.describe())


def _make_folder(
    tmp: Path, plan: Plan, data: dict[str, Any], options: RunOptions, mdps: list[TabularMDP], executor: Executor
) -> tuple[FolderLock, dict[str, Any]]:
    """The new folder's first files under the temporary name `tmp`; a folder that could not be made whole (a full
    disk, a folder that cannot be written) is removed, and the reason is one MwurlError."""
    config = plan.config
    every = [config, *(p.config for p in config.points)]
    mazes = list(dict.fromkeys(m for c in every for m in c.mazes if isinstance(m, Path)))
    _check_room(tmp.parent, data, mazes)
    lock = None
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        lock = FolderLock(tmp, options.command).acquire()
        make_reserve(tmp)
        write_config(tmp, data)
        copy_mazes(tmp, mazes)
        if config.points:
            write_points(tmp, config)
        write_maps(tmp, [m for m in mdps if m.source is not None])
        manifest = _new_manifest(tmp, plan, data, options, mdps, executor)
        write_manifest(tmp, manifest)
    except OSError as e:
        if lock is not None:
            lock.release()
        shutil.rmtree(tmp, ignore_errors=True)
        raise MwurlError(
            f"{tmp.parent}: cannot create the results folder ({e.strerror or e}); nothing was kept"
        ) from None
    return lock, manifest


#: Room a new folder needs beyond its first files before the run starts, its reserve included (its rows need more,
#: as they come: a disk that fills later stops the run resumable).
ROOM_BYTES = (1 << 20) + RESERVE_BYTES


def _check_room(base: Path, data: dict[str, Any], mazes: list[Path]) -> None:
    """Refuse to start where the disk has no room for the folder's first files."""
    existing = next((p for p in (base, *base.parents) if p.exists()), Path("."))
    try:
        free = shutil.disk_usage(existing).free
    except OSError:
        return
    need = ROOM_BYTES + len(repr(data)) + sum(p.stat().st_size for p in mazes if p.is_file())
    if free < need:
        raise MwurlError(f"{base}: {free} bytes free on its disk; a results folder needs at least {need} to start")


def _new_manifest(
    tmp: Path, plan: Plan, data: dict[str, Any], options: RunOptions, mdps: list[TabularMDP], executor: Executor
) -> dict[str, Any]:
    identity = folder_identity(tmp, data)
    manifest: dict[str, Any] = {
        "format": FORMAT,
        "version": __version__,
        "command": options.command,
        "seeds": list(plan.config.seeds),
        "status": "running",
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "identity": identity,
        "executor": executor.describe(),
        "files": {},
        "journal": {"lines": 0, "link": first_link(identity["config_sha256"]), "rows": 0},
    }
    if options.overrides:
        manifest["overrides"] = options.overrides
    if environments := environments_of(mdps):
        manifest["environments"] = environments
    return manifest


def resume_experiment(run_dir: Path, options: RunOptions = RunOptions()) -> RunResult:
    """Finish an interrupted run in its own folder: the tasks not done, each from its last checkpoint.

    The folder is checked first, as `mwurl check` checks it (`folder.audit.open_folder`: its owner, config and mazes
    against their hashes, every kept row against the counts the manifest and checkpoints record); rows written after
    a task's checkpoint, and a last row cut short by a kill, are dropped, so every row ends up on disk exactly once
    and equal to the row of a run that was never interrupted."""
    run_dir = Path(run_dir)
    with FolderLock(run_dir, options.command) as lock:
        opened = open_folder(run_dir, locked_here=True)
        if opened.manifest["status"] == "complete":
            raise MwurlError(f"{run_dir}: the run is already complete; nothing to resume")
        manifest, plan = opened.manifest, opened.plan
        folder = inspect_rows(run_dir, plan, manifest, opened.journal.tasks)
        executor = choose_executor(options, plan)
        try:
            _connect(executor, options)  # before any byte of the folder changes
            journal = _prepare_resume(run_dir, opened, folder, executor, options)
            starts = {t: ((c.episodes, c.state) if c else None) for t, c in folder.starts.items()}
            counts = {t.label: dict(c.rows) for t, c in folder.starts.items() if c}
            hashes = {t.label: folder.hashes_of(t) for t, c in folder.starts.items() if c}
            writer = FolderWriter(run_dir, manifest, plan, (counts, hashes), journal, _observers(run_dir, options))
            result = _run_and_record(plan, writer, starts, executor, options, lock)
        finally:
            executor.close()
    result.starts = {t: (s[0] if s else 0) for t, s in starts.items()}
    return result


def _prepare_resume(
    run_dir: Path, opened: Opened, folder: FolderRows, executor: Executor, options: RunOptions
) -> JournalWriter:
    """The folder as the resume goes on from it: each file's rows past what is accounted for dropped, leftovers of
    interrupted writes removed, the journal's last line cut short by a kill dropped (a folder of format 3 upgraded:
    its manifest's finished tasks written as its journal), the manifest running again; the journal to append to."""
    manifest = opened.manifest
    for name in folder.files:
        keep_rows(run_dir / name, folder.keep.get(name, {}), folder.finished)
    for path in leftovers(run_dir):
        path.unlink(missing_ok=True)
    if manifest["format"] == 3:  # the one-way upgrade: see folder.manifest.ACCOUNTABLE
        start = first_link(manifest["identity"]["config_sha256"])
        record = journal_of_tasks(run_dir, manifest.pop("tasks"), start)
        manifest["format"] = FORMAT
    else:
        cut_to(run_dir, opened.journal)
        done = opened.journal
        record = {"lines": len(done.tasks), "link": done.link, "rows": done.rows}
    journal = JournalWriter(run_dir, record["link"], record["lines"], record["rows"])
    journal.sync()
    manifest["journal"] = journal.record()
    resumed = {"at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": options.command}
    manifest.setdefault("resumed", []).append({**resumed, "executor": executor.describe()})
    manifest["status"] = "running"
    make_reserve(run_dir)
    write_manifest(run_dir, manifest)
    return journal


def _run_and_record(
    plan: Plan,
    writer: FolderWriter,
    starts: dict[Task, tuple[int, bytes] | None],
    executor: Executor,
    options: RunOptions,
    lock: FolderLock,
) -> RunResult:
    """Run the given tasks into the writer's folder; rows are written in this process only, checkpoints after the
    rows they cover. However it ends, the manifest says how (complete, interrupted or failed), in one place.

    A signal stops the work between kernel calls (see `signals`); a second one marks the manifest interrupted,
    ends the workers and exits at once. A disk that fills or a folder that cannot be written stops the run the
    same way, with one MwurlError."""
    started = time.perf_counter()
    writer.begin(plan, starts)

    def stop_now(signum: int) -> None:
        """A second signal: the folder closed and marked interrupted as far as it can be at this moment (the signal
        may have come in the middle of a write: closing that file then raises), and the stop's line said anyway."""
        try:
            for step in (writer.close, lambda: _record_end(writer, "interrupted", started)):
                try:
                    step()
                except Exception:  # noqa: BLE001 - each step on its own: a failed close must not leave it running
                    pass
        finally:
            if options.urgent:
                options.urgent(writer.run_dir, signum)

    with signals.on_urgent(stop_now):
        try:
            plan = _run_stages(plan, writer, starts, executor, options.pace)
            writer.close()
            _seal(plan, writer, starts, started)
        except BaseException as e:  # noqa: BLE001 - every way a run ends is recorded here, then raised on
            writer.close()
            status, raised = _end_of(e, writer, lock)
            try:
                _record_end(writer, status, started, None if raised is e and status == "failed" else str(raised))
            except OSError:
                pass
            if raised is e:
                raise
            raise raised from None
    return RunResult(writer.run_dir)


def _end_of(e: BaseException, writer: FolderWriter, lock: FolderLock) -> tuple[str, BaseException]:
    """The manifest status of a run that ended with `e`, and what to raise for it."""
    if isinstance(e, KeyboardInterrupt | signals.Stop):
        return "interrupted", Interrupted(writer.run_dir, getattr(e, "signum", signal.SIGINT))
    if isinstance(e, SessionPaused):
        return "interrupted", Paused(writer.run_dir)
    resume = f"mwurl resume {shlex.quote(str(writer.run_dir))}"
    if isinstance(e, ClusterLost):
        return "interrupted", MwurlError(
            f"{e}; the run stopped with its rows kept: resume with: {resume} --cluster ADDRESS (or here, without "
            "--cluster)"
        )
    if isinstance(e, OSError):
        if not writer.run_dir.is_dir():
            return "interrupted", _moved(writer, lock)
        return "interrupted", MwurlError(
            f"{e.filename or writer.run_dir}: cannot write ({e.strerror or e}); the run stopped with its rows kept: "
            f"make room or fix the folder, then resume with: {resume}"
        )
    return "failed", e


def _moved(writer: FolderWriter, lock: FolderLock) -> MwurlError:
    """The folder was moved (or removed) while the run wrote it: follow it where it went, so that its manifest says
    interrupted there and the resume command names it."""
    old, now = writer.run_dir, lock.where()
    if now is None:
        return MwurlError(f"{old}: the results folder was removed while the run wrote it; nothing can be resumed")
    writer.run_dir = now
    lock.moved_to(now)
    return MwurlError(
        f"{old}: the results folder was moved to {now} while the run wrote it; the run stopped with its rows kept: "
        f"resume with: mwurl resume {shlex.quote(str(now))}"
    )


def _run_stages(plan: Plan, writer: FolderWriter, starts: dict[Task, Any], executor: Executor, pace: Pace) -> Plan:
    """The tasks, each sent with its sweep point's config alone, then a sweep's test stage (on the same executor);
    the plan with its test points."""
    _hand_out(plan, writer, list(starts), starts, executor, pace)
    tests = _select_points(plan, writer)
    if tests is None:
        return plan
    new = list(tests.tasks[len(plan.tasks) :])
    starts.update({t: None for t in new})
    writer.begin(tests, {t: None for t in new})
    _hand_out(tests, writer, new, starts, executor, pace)
    return tests


def _hand_out(
    plan: Plan, writer: FolderWriter, tasks: list[Task], starts: dict[Task, Any], executor: Executor, pace: Pace
) -> None:
    jobs = [(plan.config_of(t), t, starts[t], pace) for t in tasks]
    executor.run(jobs, lambda i, e: writer.handle(tasks[i], e) if i >= 0 else writer.note(e))


def _select_points(plan: Plan, writer: FolderWriter) -> Plan | None:
    """After a sweep's tuning points, once: each method's best point (recorded in the manifest, with the report)
    and the plan with its test points; None where there is nothing to select or it was selected before."""
    config = plan.config
    if not config.points or not (config.sweep or {}).get("select") or "selection" in writer.manifest:
        return None
    for log in writer.logs.values():
        log.sync()
    chosen = selection(config, read_csv(writer.run_dir / EVALS_CSV, kinds=column_kinds().get(EVALS_CSV)))
    tests = plan.with_selection(chosen)
    writer.manifest["selection"] = chosen
    writer.manifest["report"] = report(tests.config, chosen)
    write_points(writer.run_dir, tests.config)
    writer.save_manifest()
    return tests


def _seal(plan: Plan, writer: FolderWriter, starts: dict[Task, Any], started: float) -> None:
    """After the last task: the files in plan order, the manifest complete."""
    run_dir, manifest = writer.run_dir, writer.manifest
    whole = set(starts) == set(plan.tasks) and all(s is None for s in starts.values())
    sort_rows(run_dir, plan, list(manifest["files"]), writer.blocks if whole else None)
    for path in leftovers(run_dir):
        path.unlink(missing_ok=True)
    if (run_dir / CHECKPOINTS).is_dir() and not any((run_dir / CHECKPOINTS).iterdir()):
        (run_dir / CHECKPOINTS).rmdir()
    _record_end(writer, "complete", started)


def _record_end(writer: FolderWriter, status: str, started: float, failure: str | None = None) -> None:
    """The manifest says how the run ended, with the size of every CSV as the run leaves it (what `mwurl status`
    compares, cheaply, with the files); on a full disk the folder's reserve makes the room to say it."""
    writer.manifest.update(
        status=status,
        finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        wall_seconds=round(time.perf_counter() - started, 3),
        sizes=file_sizes(writer.run_dir, [*writer.manifest["files"], JOURNAL]),
    )
    try:
        try:
            writer.save_manifest()
        except OSError as e:
            if e.errno not in (errno.ENOSPC, errno.EDQUOT) or not release_reserve(writer.run_dir):
                raise
            writer.save_manifest()
        release_reserve(writer.run_dir)
    finally:
        for o in writer.observers:
            if isinstance(o, ProgressRecord):
                o.run_dir = writer.run_dir  # the folder may have moved (see `_moved`)
        writer.ended(status, failure)
