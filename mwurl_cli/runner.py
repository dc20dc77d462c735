"""Config -> for each maze x method x seed: episodes, exact evaluation every `eval_every` episodes, rows on disk."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import shlex
import shutil
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli import __version__, signals
from mwurl_cli.checkpoint import restore_state, save_state
from mwurl_cli.config import HORIZON_STATES_MAX, Config, base_method, config_to_dict, load_config
from mwurl_cli.errors import MwurlError
from mwurl_cli.feedback import SessionPaused
from mwurl_cli.integrity import (
    FORMAT,
    Checkpoint,
    FileRows,
    FolderLock,
    check_identity,
    check_manifest,
    checkpoint_path,
    folder_identity,
    keep_rows,
    leftovers,
    manifest_path,
    read_checkpoint,
    scan_file,
    write_checkpoint,
)
from mwurl_cli.maze import load_maze
from mwurl_cli.mdp import TabularMDP, build_mdp, evaluate_policy, optimal_values, stationary_reference
from mwurl_cli.methods import EPISODE_FIELDS, REGISTRY, Setting
from mwurl_cli.pool import run_pool
from mwurl_cli.results import (
    CHECKPOINTS,
    CONFIG_YAML,
    EPISODE_COLUMNS,
    EPISODES_CSV,
    EVAL_COLUMNS,
    EVALS_CSV,
    POLICY_COLUMNS,
    CsvLog,
    copy_mazes,
    format_rows,
    read_manifest,
    sort_rows,
    write_config,
    write_manifest,
)


@dataclass(frozen=True)
class Task:
    """One method on one maze with one seed index: the unit of work and of parallelism."""

    method: str
    maze: Path
    seed: int

    @property
    def label(self) -> str:
        return f"{self.method}/{self.maze.stem}/seed {self.seed}"


class Interrupted(Exception):
    """The run was stopped by Ctrl-C, SIGTERM (signum 2, 15) or a paused session (0); finished rows are on disk and
    the manifest says so."""

    def __init__(self, run_dir: Path, signum: int):
        super().__init__(f"interrupted; finished rows are in {run_dir}")
        self.run_dir, self.signum = run_dir, signum


def plan_tasks(config: Config) -> list[Task]:
    """Every maze x method x seed of the config, in that order."""
    return [Task(m, maze, k) for maze in config.mazes for m in config.method_names for k in config.seeds]


def prepare_mdp(config: Config, maze_path: Path) -> TabularMDP:
    """Load one maze of the config and build its model; a config that does not fit the maze raises MwurlError."""
    maze = load_maze(maze_path)
    wind = config.dynamics.wind
    if wind is not None and len(wind) != maze.width:
        raise MwurlError(
            f"{config.source}: dynamics.wind lists {len(wind)} columns but {maze_path} is {maze.width} wide"
        )
    return build_mdp(maze, config.dynamics, config.rewards)


def check_config(config: Config) -> list[TabularMDP]:
    """Everything `run` would refuse, without running: mazes parse, fit the config and suit every method."""
    mdps = [prepare_mdp(config, path) for path in config.mazes]
    setting = Setting(config.gamma, config.max_steps, config.episodes)
    for mdp, path in zip(mdps, config.mazes, strict=True):
        if config.max_steps * mdp.n_states > HORIZON_STATES_MAX:
            raise MwurlError(
                f"{config.source}: max_steps {config.max_steps} x {mdp.n_states} states of {path} = "
                f"{config.max_steps * mdp.n_states:.3g} per exact evaluation; at most "
                f"{HORIZON_STATES_MAX:.0e}: lower max_steps"
            )
        for name, params in config.methods:
            spec = REGISTRY[base_method(name)]
            if spec.check:
                spec.check(mdp, params, setting, f"{path}: ")
    return mdps


def seed_sequence(config: Config, k: int) -> np.random.SeedSequence:
    """The randomness of seed index k: the same whether k runs alone, among others, in parallel or again."""
    return np.random.SeedSequence([config.seed, k])


def eval_points(config: Config) -> list[int]:
    """Episode counts after which the policy is evaluated: 0, eval_every, 2 eval_every, ..., episodes."""
    points = list(range(0, config.episodes, config.eval_every))
    return [*points, config.episodes]


Emit = Callable[[str, Any], None]


#: A running task checkpoints its method at most this often (seconds of its own compute), after the rows of a chunk;
#: MWURL_CHECKPOINT_SECONDS=0 checkpoints after every chunk and evaluation point (the resume tests use it).
CHECKPOINT_SECONDS = float(os.environ.get("MWURL_CHECKPOINT_SECONDS", "2.0"))
#: Episodes between evaluation points run in calls of about this many seconds of compute; 0 runs one episode per
#: call (a test uses it: the rows must not depend on how a stretch is cut).
CHUNK_SECONDS = float(os.environ.get("MWURL_CHUNK_SECONDS", "0.5"))


Rater = Callable[[Task, TabularMDP], Any]


def run_task(
    config: Config, task: Task, emit: Emit, start: tuple[int, bytes] | None = None, rater: Rater | None = None
) -> None:
    """Run one task, or continue it from a checkpoint `start` = (episodes done, method state).

    Emits, for every chunk of episodes between two evaluation points, ("episodes", (csv text, episodes)) and
    ("extra", (file, columns, csv text, rows)); at every evaluation point ("evals", (csv text, 1)); now and then, after
    those, ("checkpoint", (episodes done, state)); at the end the final policy and ("done", timing). A checkpoint
    therefore never runs ahead of the rows emitted before it. Rows are formatted here, so that parallel workers, not
    the main process, do that work.
    """
    mdp = prepare_mdp(config, task.maze)
    spec = REGISTRY[base_method(task.method)]
    setting = Setting(config.gamma, config.max_steps, config.episodes)
    params = config.params_of(task.method)
    extra = {"feedback": rater(task, mdp)} if rater and getattr(params, "feedback", None) == "human" else {}
    method = spec.build(mdp, params, setting, seed_sequence(config, task.seed), **extra)
    done = 0
    if start is not None:
        done = start[0]
        restore_state(method, mdp, start[1])
    v_star, q_star = optimal_values(mdp, config.gamma, config.max_steps)
    optimal = float(v_star[mdp.start])
    stationary = float(stationary_reference(mdp, config.gamma, config.max_steps, q_star))
    key = (task.method, task.maze.stem, task.seed)
    steps, busy, since = 0, 0.0, 0.0
    evals = set(eval_points(config))
    syncs = set(getattr(method, "sync_points", list)())
    chunk = 1  # episodes per call between points, grown to about CHUNK_SECONDS of compute (rows do not depend on it)
    first_call: tuple[int, float] | None = None  # steps and seconds of the first call, which compiles or loads kernels
    for point in sorted(p for p in evals | syncs if p > done or (p == 0 and start is None)):
        while done < point:
            # A long stretch between evaluations is run in chunks, so that its rows, the progress bar and the
            # checkpoints keep coming; a session with sync points (a person rating) runs its rounds whole.
            count = point - done if syncs else min(point - done, chunk)
            t0 = time.perf_counter()
            out = method.run_episodes(done, count)
            took = time.perf_counter() - t0
            busy += took
            since += took
            steps += int(out["steps"].sum())
            first_call = first_call or (int(out["steps"].sum()), took)
            columns = [out[f].tolist() for f in EPISODE_FIELDS]
            emit("episodes", (format_rows([(*key, done + i, *(c[i] for c in columns)) for i in range(count)]), count))
            drain = getattr(method, "drain_logs", None)
            for name, (cols, rows) in (drain() if drain else {}).items():
                if rows:
                    emit("extra", (name, cols, format_rows([(*key, *row) for row in rows]), len(rows)))
            done += count
            if took < CHUNK_SECONDS / 2:
                chunk *= 2
            elif took > 2 * CHUNK_SECONDS:
                chunk = max(1, chunk // 2)
            if done < point and since >= CHECKPOINT_SECONDS:
                emit("checkpoint", (done, save_state(method, mdp)))
                since = 0.0
        if point in evals:
            policy = method.policy()
            ev = evaluate_policy(mdp, policy, config.gamma, config.max_steps)
            row = (*key, done, ev.value, ev.success_probability, optimal, optimal - ev.value, stationary)
            emit("evals", (format_rows([row]), 1))
        due = since >= CHECKPOINT_SECONDS or (point in syncs and getattr(method, "checkpoint_always", False))
        if due and done < config.episodes:
            emit("checkpoint", (done, save_state(method, mdp)))
            since = 0.0
    rows = [(s, int(r), int(c), float(ev.values[s]), *map(float, policy[s])) for s, (r, c) in enumerate(mdp.cells)]
    emit("extra", ("policies.csv", POLICY_COLUMNS, format_rows([(*key, *row) for row in rows]), len(rows)))
    first_steps, first_seconds = first_call or (0, 0.0)
    emit(
        "done", {"steps": steps, "seconds": busy, "first_call_steps": first_steps, "first_call_seconds": first_seconds}
    )


@dataclass
class RunResult:
    """Where a finished run is, and what its tasks took."""

    run_dir: Path
    timings: dict[str, dict[str, float]]


Progress = Callable[[Task, str, int], None]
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
) -> RunResult:
    """Run every task of the config into a new results folder; returns the folder.

    `progress(task, kind, n)` is called with kind "episodes" (n episodes finished) and "done". The folder is made
    under a temporary name and appears whole (config, mazes, manifest, owner lock), so it is either not there or
    resumable.
    """
    check_config(config)
    signals.check()
    data = config_to_dict(config)
    tmp = Path(out) / f".{config.name}.{os.getpid()}.partial"
    with signals.on_urgent(lambda signum: shutil.rmtree(tmp, ignore_errors=True)):
        lock, manifest = _make_folder(tmp, config, data, command)
        run_dir = place_run_dir(Path(out), config.name, tmp)
        lock.moved_to(run_dir)
    try:
        counts = {t.label: {} for t in plan_tasks(config)}
        hashes: dict[str, dict[str, Any]] = {t.label: {} for t in plan_tasks(config)}
        return _execute(
            config,
            run_dir,
            manifest,
            {t: None for t in plan_tasks(config)},
            counts,
            hashes,
            jobs,
            progress,
            rater,
            urgent,
        )
    finally:
        lock.release()


def _make_folder(tmp: Path, config: Config, data: dict[str, Any], command: str) -> tuple[FolderLock, dict[str, Any]]:
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
    except OSError as e:
        raise MwurlError(f"{tmp.parent}: cannot create the results folder ({e.strerror or e})") from None
    lock = FolderLock(tmp, command).acquire()
    write_config(tmp, data)
    copy_mazes(tmp, config.mazes)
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
    write_manifest(tmp, manifest)
    return lock, manifest


def resume_experiment(
    run_dir: Path,
    jobs: int | None = None,
    command: str = "",
    progress: Progress | None = None,
    rater: Rater | None = None,
    urgent: Urgent | None = None,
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
        result = _execute(config, run_dir, manifest, starts, counts, hashes, jobs, progress, rater, urgent)
    return result, {t: (s[0] if s else 0) for t, s in starts.items()}


@dataclass
class FolderRows:
    """A results folder checked against its config: finished tasks, where each unfinished one restarts, and per
    file the rows to keep of each unfinished task."""

    finished: set[tuple[str, str, int]]
    starts: dict[Task, Checkpoint | None]
    keep: dict[str, dict[tuple[str, str, int], int]]
    files: dict[str, FileRows]

    def hashes_of(self, task: Task) -> dict[str, Any]:
        """The running SHA-256 of each file's kept rows of an unfinished task, for the writer to go on with."""
        return {name: rows.hashes[_key(task)] for name, rows in self.files.items() if _key(task) in rows.hashes}


def inspect_rows(run_dir: Path, config: Config, manifest: dict[str, Any]) -> FolderRows:
    """Account for every row of the folder: a finished task's rows must be exactly those the manifest counts, an
    unfinished one's at least those its checkpoint covers (none without one). The first discrepancy raises
    MwurlError naming the file, the line or the task, and what to do."""
    plan = {_key(t): t for t in plan_tasks(config)}
    finished, starts, expected, digests = set(), {}, {}, {}
    for key, task in plan.items():
        done = manifest["tasks"].get(task.label)
        if done is not None:
            finished.add(key)
            expected[key], digests[key] = done["rows"], done["sha256"]
            continue
        path = checkpoint_path(run_dir, task.label)
        starts[task] = read_checkpoint(path, task.label, config.episodes) if path.is_file() else None
        expected[key], digests[key] = (starts[task].rows, starts[task].digests) if starts[task] else ({}, {})
    files, keep = {}, {}
    for name in {n for rows in expected.values() for n in rows} - set(manifest["files"]):
        raise MwurlError(
            f"{manifest_path(run_dir)}: rows of {name} are counted but the file is not listed; the manifest was edited"
        )
    for name, columns in manifest["files"].items():
        limit = {key: rows.get(name, 0) for key, rows in expected.items()}
        path = run_dir / name
        if not path.is_file():
            lost = sum(limit.values())
            if lost:
                raise MwurlError(f"{path}: missing, but it held {lost} counted rows; restore it, or start a new run")
            continue
        scanned = scan_file(path, columns, set(plan), eval_points(config) if name == EVALS_CSV else None, limit)
        if scanned.partial and manifest["status"] == "complete":
            raise MwurlError(f"{path}: its last line is cut short in a complete run; the file was damaged")
        for key, want in limit.items():
            have = scanned.counts.get(key, 0)
            if have < want or (key in finished and have != want):
                label = plan[key].label
                what = "the finished task wrote" if key in finished else "its checkpoint covers"
                fix = (
                    "restore the file, or start a new run"
                    if key in finished
                    else f"restore the file, or delete {checkpoint_path(run_dir, label)} to rerun that task"
                )
                raise MwurlError(
                    f"{path}: {label} has {have} rows where {what} {want} (rows were lost or duplicated); {fix}"
                )
            if want and scanned.hashes[key].hexdigest() != digests[key].get(name):
                raise MwurlError(
                    f"{path}: the rows of {plan[key].label} differ from those the run wrote (their SHA-256 "
                    "does not match); the file was edited: restore it, or start a new run"
                )
        files[name], keep[name] = scanned, {k: v for k, v in limit.items() if k not in finished}
    return FolderRows(finished, starts, keep, files)


def resumable(run_dir: Path) -> tuple[dict[str, Any], Config]:
    """The manifest and config of a folder that can be resumed: not complete, its manifest of the right shape, its
    config and mazes as they were when the run started, its config still valid; else one MwurlError."""
    manifest = check_manifest(manifest_path(run_dir), read_manifest(run_dir))
    if manifest["status"] == "complete":
        raise MwurlError(f"{run_dir}: the run is already complete; nothing to resume")
    check_identity(run_dir, manifest["identity"])
    config = load_run_config(run_dir)
    check_config(config)
    return manifest, config


def load_run_config(run_dir: Path) -> Config:
    """The config a results folder was run with, on the copies of its mazes kept in the folder."""
    path = run_dir / CONFIG_YAML
    if not path.is_file():
        raise MwurlError(f"{run_dir}: not a results folder (no {CONFIG_YAML})")
    config = load_config(path)
    mazes = tuple(run_dir / "mazes" / p.name if (run_dir / "mazes" / p.name).is_file() else p for p in config.mazes)
    return dataclasses.replace(config, mazes=mazes)


def _key(task: Task) -> tuple[str, str, int]:
    return task.method, task.maze.stem, task.seed


class _Writer:
    """The one writer of a folder: rows appended and flushed in arrival order and counted per task and file;
    checkpoints after the rows they cover (fsynced first); a finished task's counts in the manifest."""

    def __init__(
        self,
        run_dir: Path,
        manifest: dict[str, Any],
        counts: dict[str, dict[str, int]],
        hashes: dict[str, dict[str, Any]],
        progress: Progress | None,
    ):
        self.run_dir, self.manifest, self.counts, self.progress = run_dir, manifest, counts, progress
        self.hashes = hashes  # task label -> file -> running SHA-256 of the rows written
        self.logs: dict[str, CsvLog] = {}
        self.open(EPISODES_CSV, EPISODE_COLUMNS)
        self.open(EVALS_CSV, EVAL_COLUMNS)

    def open(self, name: str, columns: tuple[str, ...]) -> CsvLog:
        if name not in self.logs:
            if name not in self.manifest["files"]:
                self.manifest["files"][name] = list(columns)
                write_manifest(self.run_dir, self.manifest)  # a file's header is recorded before its first row
            self.logs[name] = CsvLog(self.run_dir / name, columns)
        return self.logs[name]

    def handle(self, task: Task, kind: str, payload: Any) -> None:
        rows, hashes = self.counts[task.label], self.hashes[task.label]
        if kind == "done":
            self.manifest["tasks"][task.label] = {**payload, "rows": rows, "sha256": _digests(hashes)}
            write_manifest(self.run_dir, self.manifest)
            checkpoint_path(self.run_dir, task.label).unlink(missing_ok=True)
        elif kind == "checkpoint":
            for log in self.logs.values():
                log.sync()
            write_checkpoint(
                checkpoint_path(self.run_dir, task.label),
                task.label,
                payload[0],
                dict(rows),
                _digests(hashes),
                payload[1],
            )
        else:
            name, columns, text, n = (
                (EPISODES_CSV, EPISODE_COLUMNS, *payload)
                if kind == "episodes"
                else (EVALS_CSV, EVAL_COLUMNS, *payload)
                if kind == "evals"
                else (payload[0], ("method", "maze", "seed", *payload[1]), payload[2], payload[3])
            )
            self.open(name, columns).append(text)
            rows[name] = rows.get(name, 0) + n
            if name not in hashes:
                hashes[name] = hashlib.sha256()
            hashes[name].update(text.encode("utf-8"))
        if self.progress:
            self.progress(task, kind, payload[1] if kind == "episodes" else 0)

    def close(self) -> None:
        for log in self.logs.values():
            try:
                log.close()
            except OSError:
                pass


def _digests(hashes: dict[str, Any]) -> dict[str, str]:
    """The SHA-256 so far of a task's rows in each file (the hash objects go on with later rows)."""
    return {name: h.hexdigest() for name, h in hashes.items()}


def _execute(
    config: Config,
    run_dir: Path,
    manifest: dict[str, Any],
    starts: dict[Task, tuple[int, bytes] | None],
    counts: dict[str, dict[str, int]],
    hashes: dict[str, dict[str, Any]],
    jobs: int | None,
    progress: Progress | None,
    rater: Rater | None = None,
    urgent: Urgent | None = None,
) -> RunResult:
    """Run the given tasks into run_dir; the rows are written here only, checkpoints after the rows they cover.

    A signal stops the work between kernel calls (see `signals`); a second one marks the manifest interrupted,
    ends the workers and exits at once. A disk that fills or a folder that cannot be written stops the run the
    same way, with one MwurlError."""
    writer = _Writer(run_dir, manifest, counts, hashes, progress)
    started = time.perf_counter()

    def stop_now(signum: int) -> None:
        writer.close()
        _finish(manifest, run_dir, "interrupted", started)
        if urgent:
            urgent(run_dir, signum)

    tasks = list(starts)
    with signals.on_urgent(stop_now):
        try:
            # A person rating at this terminal is one, so a session runs its tasks here, one after the other.
            n_jobs = 1 if rater else max(1, min(jobs or os.cpu_count() or 1, len(tasks)))
            if n_jobs == 1:
                for task in tasks:

                    def emit(kind: str, payload: Any, task: Task = task) -> None:
                        writer.handle(task, kind, payload)
                        signals.check()  # between kernel calls: the rows of this chunk are written

                    signals.check()
                    run_task(config, task, emit, starts[task], rater)
            else:
                run_pool(
                    _work,
                    [(config, t, starts[t]) for t in tasks],
                    n_jobs,
                    lambda i, kind, payload: writer.handle(tasks[i], kind, payload),
                )
            writer.close()
            order = {_key(t): i for i, t in enumerate(plan_tasks(config))}
            sort_rows(run_dir, order, list(manifest["files"]))
            for path in leftovers(run_dir):
                path.unlink(missing_ok=True)
            if (run_dir / CHECKPOINTS).is_dir() and not any((run_dir / CHECKPOINTS).iterdir()):
                (run_dir / CHECKPOINTS).rmdir()
            _finish(manifest, run_dir, "complete", started)
        except (KeyboardInterrupt, signals.Stop, SessionPaused) as e:
            writer.close()
            _finish(manifest, run_dir, "interrupted", started)
            signum = 0 if isinstance(e, SessionPaused) else e.signum if isinstance(e, signals.Stop) else signal.SIGINT
            raise Interrupted(run_dir, signum) from None
        except OSError as e:
            writer.close()
            try:
                _finish(manifest, run_dir, "interrupted", started)
            except OSError:
                pass
            where = e.filename or run_dir
            raise MwurlError(
                f"{where}: cannot write ({e.strerror or e}); the run stopped with its rows kept: make room or "
                f"fix the folder, then resume with: mwurl run --resume {shlex.quote(str(run_dir))}"
            ) from None
        except BaseException:
            writer.close()
            _finish(manifest, run_dir, "failed", started)
            raise
    return RunResult(run_dir, manifest["tasks"])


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


def _work(job: tuple[Config, Task, tuple[int, bytes] | None], emit: Callable[[str, Any], None]) -> None:
    """One task in a worker process (see `pool`)."""
    config, task, start = job
    run_task(config, task, emit, start)
