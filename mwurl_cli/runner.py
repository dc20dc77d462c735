"""Config -> for each maze x method x seed: episodes, exact evaluation every `eval_every` episodes, rows on disk."""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import signal
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from queue import Empty
from typing import Any

import numpy as np

from mwurl_cli import __version__
from mwurl_cli.checkpoint import restore_state, save_state
from mwurl_cli.config import Config, base_method, config_to_dict, load_config
from mwurl_cli.errors import MwurlError
from mwurl_cli.feedback import SessionPaused
from mwurl_cli.maze import load_maze
from mwurl_cli.mdp import TabularMDP, build_mdp, evaluate_policy, optimal_values
from mwurl_cli.methods import EPISODE_FIELDS, REGISTRY, Setting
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
    create_run_dir,
    format_rows,
    read_checkpoint,
    read_manifest,
    sort_rows,
    truncate_rows,
    write_checkpoint,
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
        raise MwurlError(f"{config.source}: dynamics.wind lists {len(wind)} columns but {maze_path} is {maze.width} wide")
    return build_mdp(maze, config.dynamics, config.rewards)


def check_config(config: Config) -> list[TabularMDP]:
    """Everything `run` would refuse, without running: mazes parse, fit the config and suit every method."""
    mdps = [prepare_mdp(config, path) for path in config.mazes]
    setting = Setting(config.gamma, config.max_steps, config.episodes)
    for mdp, path in zip(mdps, config.mazes, strict=True):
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


def run_task(config: Config, task: Task, emit: Emit, start: tuple[int, bytes] | None = None,
             rater: Rater | None = None) -> None:
    """Run one task, or continue it from a checkpoint `start` = (episodes done, method state).

    Emits, for every chunk of episodes between two evaluation points, ("episodes", (csv text, episodes)) and
    ("extra", (file, columns, csv text)); at every evaluation point ("evals", (csv text, 1)); now and then, after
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
    optimal = float(optimal_values(mdp, config.gamma, config.max_steps)[0][mdp.start])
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
                    emit("extra", (name, cols, format_rows([(*key, *row) for row in rows])))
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
            emit("evals", (format_rows([(*key, done, ev.value, ev.success_probability, optimal, optimal - ev.value)]), 1))
        due = since >= CHECKPOINT_SECONDS or (point in syncs and getattr(method, "checkpoint_always", False))
        if due and done < config.episodes:
            emit("checkpoint", (done, save_state(method, mdp)))
            since = 0.0
    rows = [(s, int(r), int(c), float(ev.values[s]), *map(float, policy[s])) for s, (r, c) in enumerate(mdp.cells)]
    emit("extra", ("policies.csv", POLICY_COLUMNS, format_rows([(*key, *row) for row in rows])))
    first_steps, first_seconds = first_call or (0, 0.0)
    emit("done", {"steps": steps, "seconds": busy, "first_call_steps": first_steps, "first_call_seconds": first_seconds})


@dataclass
class RunResult:
    """Where a finished run is, and what its tasks took."""

    run_dir: Path
    timings: dict[str, dict[str, float]]


Progress = Callable[[Task, str, int], None]


def run_experiment(config: Config, out: Path = Path("results"), jobs: int | None = None, command: str = "",
                   progress: Progress | None = None, rater: Rater | None = None) -> RunResult:
    """Run every task of the config into a new results folder; returns the folder.

    `progress(task, kind, n)` is called with kind "episodes" (n episodes finished) and "done".
    """
    check_config(config)
    run_dir = create_run_dir(out, config.name)
    write_config(run_dir, config_to_dict(config))
    copy_mazes(run_dir, config.mazes)
    manifest: dict[str, Any] = {
        "version": __version__, "command": command, "seeds": list(config.seeds), "status": "running",
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "tasks": {},
    }
    write_manifest(run_dir, manifest)
    return _execute(config, run_dir, manifest, {t: None for t in plan_tasks(config)}, jobs, progress, rater)


def resume_experiment(run_dir: Path, jobs: int | None = None, command: str = "", progress: Progress | None = None,
                      rater: Rater | None = None) -> tuple[RunResult, dict[Task, int]]:
    """Finish an interrupted run in its own folder: the tasks not done, each from its last checkpoint.

    Rows written after that checkpoint (and a last row cut short by a kill) are dropped first, so every row ends up
    on disk exactly once and equal to the row of a run that was never interrupted. Returns the result and, per task
    resumed, the episodes it started from.
    """
    manifest = read_manifest(run_dir)
    if manifest.get("status") == "complete":
        raise MwurlError(f"{run_dir}: the run is already complete; nothing to resume")
    config = load_run_config(run_dir)
    check_config(config)
    starts: dict[Task, tuple[int, bytes] | None] = {}
    for task in plan_tasks(config):
        if task.label in manifest.get("tasks", {}):
            continue
        path = run_dir / CHECKPOINTS / f"{_slug(task.label)}.pkl"
        starts[task] = read_checkpoint(path) if path.is_file() else None
    keep = {(t.method, t.maze.stem, t.seed): (s[0] if s else 0) for t, s in starts.items()}
    truncate_rows(run_dir, keep)
    manifest.setdefault("resumed", []).append({"at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": command})
    manifest["status"] = "running"
    write_manifest(run_dir, manifest)
    result = _execute(config, run_dir, manifest, starts, jobs, progress, rater)
    return result, {t: (s[0] if s else 0) for t, s in starts.items()}


def load_run_config(run_dir: Path) -> Config:
    """The config a results folder was run with, on the copies of its mazes kept in the folder."""
    path = run_dir / CONFIG_YAML
    if not path.is_file():
        raise MwurlError(f"{run_dir}: not a results folder (no {CONFIG_YAML})")
    config = load_config(path)
    mazes = tuple(run_dir / "mazes" / p.name if (run_dir / "mazes" / p.name).is_file() else p for p in config.mazes)
    return dataclasses.replace(config, mazes=mazes)


def _execute(config: Config, run_dir: Path, manifest: dict[str, Any], starts: dict[Task, tuple[int, bytes] | None],
             jobs: int | None, progress: Progress | None, rater: Rater | None = None) -> RunResult:
    """Run the given tasks into run_dir; the rows are written here only, checkpoints after the rows they cover."""
    logs: dict[str, CsvLog] = {"episodes": CsvLog(run_dir / EPISODES_CSV, EPISODE_COLUMNS),
                               "evals": CsvLog(run_dir / EVALS_CSV, EVAL_COLUMNS)}
    started = time.perf_counter()

    def handle(task: Task, kind: str, payload: Any) -> None:
        if kind == "done":
            manifest["tasks"][task.label] = payload
            write_manifest(run_dir, manifest)
            (run_dir / CHECKPOINTS / f"{_slug(task.label)}.pkl").unlink(missing_ok=True)
        elif kind == "checkpoint":
            write_checkpoint(run_dir / CHECKPOINTS / f"{_slug(task.label)}.pkl", payload)
        elif kind == "extra":
            name, columns, text = payload
            if name not in logs:
                logs[name] = CsvLog(run_dir / name, ("method", "maze", "seed", *columns))
            logs[name].append(text)
        else:
            logs[kind].append(payload[0])
        if progress:
            progress(task, kind, payload[1] if kind == "episodes" else 0)

    previous = signal.signal(signal.SIGTERM, _raise_interrupt) if _main_thread() else None
    tasks = list(starts)
    try:
        # A person rating at this terminal is one, so a session runs its tasks here, one after the other.
        n_jobs = 1 if rater else max(1, min(jobs or os.cpu_count() or 1, len(tasks)))
        if n_jobs == 1:
            for task in tasks:
                run_task(config, task, lambda kind, payload, task=task: handle(task, kind, payload), starts[task], rater)
        else:
            _run_parallel(config, tasks, [starts[t] for t in tasks], n_jobs, handle)
    except (KeyboardInterrupt, _Terminated, SessionPaused) as e:
        _finish(manifest, run_dir, "interrupted", started)
        signum = 0 if isinstance(e, SessionPaused) else signal.SIGTERM if isinstance(e, _Terminated) else signal.SIGINT
        raise Interrupted(run_dir, signum) from None
    except BaseException:
        _finish(manifest, run_dir, "failed", started)
        raise
    finally:
        for log in logs.values():
            log.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    order = {(t.method, t.maze.stem, t.seed): i for i, t in enumerate(plan_tasks(config))}
    sort_rows(run_dir, order)
    if (run_dir / CHECKPOINTS).is_dir() and not any((run_dir / CHECKPOINTS).iterdir()):
        (run_dir / CHECKPOINTS).rmdir()
    _finish(manifest, run_dir, "complete", started)
    return RunResult(run_dir, manifest["tasks"])


def _slug(label: str) -> str:
    return label.replace("/", "__").replace(" ", "-").replace("@", "_at_")


def _finish(manifest: dict[str, Any], run_dir: Path, status: str, started: float) -> None:
    manifest.update(status=status, finished=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    wall_seconds=round(time.perf_counter() - started, 3))
    write_manifest(run_dir, manifest)


class _Terminated(Exception):
    """SIGTERM, turned into an exception so the run stops like on Ctrl-C."""


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise _Terminated()


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


_QUEUE: Any = None


def _init_worker(queue: Any) -> None:
    global _QUEUE
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what an interrupt does, and stops workers
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _QUEUE = queue


def _worker(config: Config, index: int, task: Task, start: tuple[int, bytes] | None) -> None:
    run_task(config, task, lambda kind, payload: _QUEUE.put((index, kind, payload)), start)


def _run_parallel(config: Config, tasks: list[Task], starts: list[tuple[int, bytes] | None], n_jobs: int,
                  handle: Callable[[Task, str, Any], None]) -> None:
    """Run tasks in `n_jobs` worker processes; their rows come back through a queue and are written here only."""
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    pool = ProcessPoolExecutor(n_jobs, mp_context=ctx, initializer=_init_worker, initargs=(queue,))
    try:
        pending = {pool.submit(_worker, config, i, t, starts[i]) for i, t in enumerate(tasks)}
        remaining = len(tasks)
        while remaining:
            try:
                index, kind, payload = queue.get(timeout=0.1)
            except Empty:
                done, pending = wait(pending, timeout=0, return_when=FIRST_COMPLETED)
                for future in done:
                    future.result()  # a worker's exception is raised here, with its traceback
                continue
            handle(tasks[index], kind, payload)
            remaining -= kind == "done"
    except BaseException:
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
