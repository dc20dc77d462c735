"""The one writer of a results folder: it applies the events of every task, wherever the task ran."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli.folder.integrity import checkpoint_path, write_checkpoint
from mwurl_cli.folder.results import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS, EVALS_CSV, CsvLog, write_manifest
from mwurl_cli.run.plan import Task
from mwurl_cli.run.task_loop import Checkpoint, Done, Event, Rows

#: The most episodes.csv rows kept in memory for the summary (about 40 bytes each); a longer run's summary reads
#: its folder back instead.
KEPT_ROWS = 5_000_000

#: A finished task is recorded in the manifest at most this often (and always when the run ends or stops): the
#: manifest lists every finished task, so writing it after each of a thousand short tasks costs time quadratic in
#: their number. A task finished since the last write and lost to a kill (SIGKILL, power) is simply run again by
#: `mwurl resume`, its rows dropped first: the folder stays exact.
MANIFEST_SECONDS = 1.0

#: progress(task, kind, n): kind "episodes" (n episodes finished), "evals", "rows" (a method's log), "checkpoint"
#: or "done" (n = 0).
Progress = Callable[[Task, str, int], None]


class FolderWriter:
    """Rows appended and flushed in arrival order and counted (and hashed) per task and file; checkpoints after the
    rows they cover (fsynced first); a finished task's timing, counts and hashes in the manifest."""

    def __init__(
        self,
        run_dir: Path,
        manifest: dict[str, Any],
        counts: dict[str, dict[str, int]],
        hashes: dict[str, dict[str, Any]],
        progress: Progress | None,
        prefix: tuple[str, ...] = (),
    ):
        self.run_dir, self.manifest, self.counts, self.progress = run_dir, manifest, counts, progress
        self.hashes = hashes  # task label -> file -> running SHA-256 of the rows written
        self.logs: dict[str, CsvLog] = {}
        self.arrivals: dict[str, list[Task]] = {}  # file -> the tasks in the order their rows came
        self.blocks: dict[str, list[tuple[Task, int, int]]] = {}  # file -> (task, byte offset, length) per append
        #: file -> task -> the numeric columns of its rows, for the summary (see `tables`)
        self.values: dict[str, dict[Task, list[dict[str, Any]]]] | None = {EPISODES_CSV: {}, EVALS_CSV: {}}
        self.kept = 0
        self.saved = time.monotonic()  # when the manifest was last written
        self.open(EPISODES_CSV, (*prefix, *EPISODE_COLUMNS))  # prefix: ("point",) in a sweep
        self.open(EVALS_CSV, (*prefix, *EVAL_COLUMNS))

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
            seen = self.arrivals.setdefault(event.file, [])
            if not seen or seen[-1] != task:
                seen.append(task)
            if event.values is not None and self.values is not None:
                self.values[event.file].setdefault(task, []).append(event.values)
                self.kept += event.count
                if self.kept > KEPT_ROWS:
                    self.values = None  # too long a run to hold: its summary reads the folder
            kind = {EPISODES_CSV: "episodes", EVALS_CSV: "evals"}.get(event.file, "rows")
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
            kind = "done"
        else:  # pragma: no cover - a programming error
            raise TypeError(f"not an event: {event!r}")
        if self.progress:
            self.progress(task, kind, event.episodes if isinstance(event, Rows) else 0)

    def unordered(self, order: list[Task]) -> set[str]:
        """The files whose rows this writer did not receive one task after the other in `order`."""
        rank = {t: i for i, t in enumerate(order)}
        return {
            name
            for name, seen in self.arrivals.items()
            if len(set(seen)) != len(seen) or any(rank[a] > rank[b] for a, b in zip(seen, seen[1:], strict=False))
        }

    def in_order(self, name: str, order: list[Task]) -> list[tuple[int, int]]:
        """The byte ranges of a file's appends in plan `order`, each task's in the order they came (every row of
        the file must have come through this writer: a fresh run that ran whole)."""
        rank = {t: i for i, t in enumerate(order)}
        ranked = sorted(range(len(self.blocks.get(name, []))), key=lambda i: (rank[self.blocks[name][i][0]], i))
        return [self.blocks[name][i][1:] for i in ranked]

    def tables(self, order: list[Task]) -> dict[str, dict[str, np.ndarray]] | None:
        """episodes.csv and evals.csv as `results.read_csv` would read them back, from the rows this writer wrote
        (every task must have run whole here): the same columns and values, tasks in `order`; None when the run
        was too long to keep them (KEPT_ROWS)."""
        if self.values is None:
            return None
        out = {}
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
