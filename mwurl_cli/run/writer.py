"""The one writer of a results folder: it applies the events of every task, wherever the task ran."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mwurl_cli.config.plan import Plan, Task
from mwurl_cli.folder.integrity import checkpoint_path, write_checkpoint
from mwurl_cli.folder.results import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS, EVALS_CSV, CsvLog, write_manifest
from mwurl_cli.run.record import ProgressRecord
from mwurl_cli.run.task_loop import Checkpoint, Done, Event, Rows, Warmed
from mwurl_cli.trace import moment

#: The most episodes.csv rows kept in memory for the summary (about 40 bytes each); a longer run's summary reads
#: its folder back instead.
KEPT_ROWS = 5_000_000

#: A finished task is recorded in the manifest at most this often (and always when the run ends or stops): the
#: manifest lists every finished task, so writing it after each of a thousand short tasks costs time quadratic in
#: their number. A task finished since the last write and lost to a kill (SIGKILL, power) is simply run again by
#: `mwurl resume`, its rows dropped first: the folder stays exact.
MANIFEST_SECONDS = 1.0


class Progress(Protocol):
    """What a progress display is told: the work in all and what is already done (`start`, again for a sweep's
    test stage), that a process's kernels are ready (`ready`), and each event of a task: `progress(task, kind, n)`
    with kind "episodes" (n episodes finished), "evals", "rows" (a method's log), "checkpoint" or "done" (n = 0)."""

    def start(self, tasks: int, episodes: int, done_tasks: int, done_episodes: int, session: bool = False) -> None:
        """`session`: a person rates some task at this terminal."""

    def ready(self, event: Warmed) -> None: ...

    def __call__(self, task: Task, kind: str, n: int) -> None: ...


class _Callback:
    """A plain callable progress(task, kind, n) as a `Progress` that ignores the rest."""

    def __init__(self, fn: Callable[[Task, str, int], None]):
        self.fn = fn

    def start(self, tasks: int, episodes: int, done_tasks: int, done_episodes: int, session: bool = False) -> None:
        pass

    def ready(self, event: Warmed) -> None:
        pass

    def __call__(self, task: Task, kind: str, n: int) -> None:
        self.fn(task, kind, n)


def as_progress(progress: Progress | Callable[[Task, str, int], None] | None) -> Progress | None:
    return progress if progress is None or hasattr(progress, "start") else _Callback(progress)


class FolderWriter:
    """Rows appended and flushed in arrival order and counted (and hashed) per task and file; checkpoints after the
    rows they cover (fsynced first); a finished task's timing, counts and hashes in the manifest."""

    def __init__(
        self,
        run_dir: Path,
        manifest: dict[str, Any],
        plan: Plan,
        counts: dict[str, dict[str, int]],
        hashes: dict[str, dict[str, Any]],
        progress: Progress | None,
    ):
        self.run_dir, self.manifest, self.counts, self.progress = run_dir, manifest, counts, as_progress(progress)
        self.hashes = hashes  # task label -> file -> running SHA-256 of the rows written
        self.logs: dict[str, CsvLog] = {}
        self.blocks: dict[str, list[tuple[Task, int, int]]] = {}  # file -> (task, byte offset, length) per append
        #: file -> task -> the numeric columns of its rows, for the summary (see `tables`)
        self.values: dict[str, dict[Task, list[dict[str, Any]]]] | None = {EPISODES_CSV: {}, EVALS_CSV: {}}
        self.kept = 0
        self.saved = time.monotonic()  # when the manifest was last written
        self.record = ProgressRecord(run_dir, manifest.get("command", ""))
        self.open(EPISODES_CSV, (*plan.prefix, *EPISODE_COLUMNS))  # prefix: ("point",) in a sweep
        self.open(EVALS_CSV, (*plan.prefix, *EVAL_COLUMNS))

    def begin(self, plan: Plan, starts: dict[Task, tuple[int, bytes] | None]) -> None:
        """Tasks about to run (from their checkpoints, or their start); the progress display and the progress record
        learn what is done."""
        for task in starts:
            self.counts.setdefault(task.label, {})
            self.hashes.setdefault(task.label, {})
        finished = [t for t in plan.tasks if t.label in self.manifest["tasks"]]
        resumed = sum(s[0] for s in starts.values() if s is not None)
        total_tasks, total_episodes = plan.work()
        done = plan.work(finished)[1] + resumed
        self.record.begin(plan, {t.label for t in finished}, total_episodes, done)
        if self.progress is not None:
            self.progress.start(total_tasks, total_episodes, len(finished), done, session=plan.rated())

    def note(self, event: Warmed) -> None:
        """An event of no task: a worker's kernels are ready (compiled, or loaded from the cache)."""
        kernels = self.manifest.setdefault("kernels", {"seconds": 0.0, "compile_seconds": 0.0, "processes": 0})
        kernels["seconds"] = round(max(kernels["seconds"], event.seconds), 3)
        kernels["compile_seconds"] = round(max(kernels["compile_seconds"], event.compile_seconds), 3)
        kernels["processes"] += 1
        self.record.ready()
        if self.progress is not None:
            self.progress.ready(event)

    def open(self, name: str, columns: tuple[str, ...]) -> CsvLog:
        if name not in self.logs:
            if name not in self.manifest["files"]:
                self.manifest["files"][name] = list(columns)
                write_manifest(self.run_dir, self.manifest)  # a file's header is recorded before its first row
            self.logs[name] = CsvLog(self.run_dir / name, columns)
        return self.logs[name]

    def handle(self, task: Task, event: Event) -> None:
        rows, hashes = self.counts[task.label], self.hashes[task.label]
        if isinstance(event, Rows):
            self.blocks.setdefault(event.file, []).append(
                (task, *self.open(event.file, event.columns).append(event.text))
            )
            rows[event.file] = rows.get(event.file, 0) + event.count
            hashes.setdefault(event.file, hashlib.sha256()).update(event.text.encode("utf-8"))
            if event.values is not None and self.values is not None:
                self.values[event.file].setdefault(task, []).append(event.values)
                self.kept += event.count
                if self.kept > KEPT_ROWS:
                    self.values = None  # too long a run to hold: its summary reads the folder
            kind = {EPISODES_CSV: "episodes", EVALS_CSV: "evals"}.get(event.file, "rows")
            self.record.rows(task, event.file, event.episodes, event.values)
        elif isinstance(event, Checkpoint):
            for log in self.logs.values():
                log.sync()
            path = checkpoint_path(self.run_dir, task.label)
            write_checkpoint(path, task.label, event.episodes, dict(rows), digests(hashes), event.state)
            kind = "checkpoint"
        elif isinstance(event, Done):
            self.manifest["tasks"][task.label] = {**event.timing, "rows": rows, "sha256": digests(hashes)}
            if time.monotonic() - self.saved >= MANIFEST_SECONDS:  # see MANIFEST_SECONDS
                write_manifest(self.run_dir, self.manifest)
                self.saved = time.monotonic()
            checkpoint_path(self.run_dir, task.label).unlink(missing_ok=True)
            moment("task done")
            self.record.done(task)
            kind = "done"
        else:  # pragma: no cover - a programming error
            raise TypeError(f"not an event: {event!r}")
        if self.progress:
            self.progress(task, kind, event.episodes if isinstance(event, Rows) else 0)

    def tables(self, plan: Plan) -> dict[str, dict[str, np.ndarray]] | None:
        """episodes.csv and evals.csv as `results.read_csv` would read them back, from the rows this writer wrote
        (every task must have run whole here): the same columns and values, tasks in `order`; None when the run
        was too long to keep them (KEPT_ROWS)."""
        if self.values is None:
            return None
        out, order = {}, list(plan.tasks)
        for name, per_task in self.values.items():
            if not order:
                out[name] = {}
                continue
            chunks = [per_task[task] for task in order]
            counts = [sum(len(c["episode"]) for c in task_chunks) for task_chunks in chunks]
            key = {} if order[0].point is None else {"point": [t.point for t in order]}
            key |= {"method": [t.method for t in order], "maze": [t.maze.stem for t in order]}
            key |= {"seed": [t.seed for t in order]}
            columns = {
                c: np.repeat(np.array(v, dtype=np.int64 if c in ("point", "seed") else object), counts)
                for c, v in key.items()
            }
            flat = [ch for task_chunks in chunks for ch in task_chunks]
            out[name] = columns | {c: np.concatenate([ch[c] for ch in flat]) for c in flat[0]}
        return out

    def close(self) -> None:
        for log in self.logs.values():
            try:
                log.close()
            except OSError:
                pass


def digests(hashes: dict[str, Any]) -> dict[str, str]:
    """The SHA-256 so far of a task's rows in each file (the hash objects go on with later rows)."""
    return {name: h.hexdigest() for name, h in hashes.items()}
