"""The one writer of a results folder: it applies the events of every task, wherever the task ran."""

from __future__ import annotations

import hashlib
import time
from array import array
from pathlib import Path
from typing import Any

from mwurl_cli.config.plan import Plan, Task
from mwurl_cli.folder.checkpoints import checkpoint_path, write_checkpoint
from mwurl_cli.folder.csvs import CsvLog
from mwurl_cli.folder.journal import JournalWriter
from mwurl_cli.folder.layout import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS, EVALS_CSV
from mwurl_cli.folder.manifest import write_manifest
from mwurl_cli.run.observers import Observer
from mwurl_cli.run.task_loop import Checkpoint, Done, Event, Rows, Warmed
from mwurl_cli.trace import moment

#: The manifest records the journal's length at most this often (and always when the run ends or stops), after the
#: rows and the journal's lines are on the disk (fsynced): what it counts survives a power cut. A task's journal
#: line is written as it ends; one past the manifest's count that a kill cut short is dropped by `mwurl resume` and
#: the task run again, its rows dropped first: the folder stays exact.
MANIFEST_SECONDS = 1.0


class FolderWriter:
    """Rows appended and flushed in arrival order and counted (and hashed) per running task and file; checkpoints
    after the rows they cover (fsynced first); a finished task's counts, hashes and timing as its journal line. What
    it keeps per task is the running tasks' counts and hashes and 24 bytes per append, so its memory does not grow
    with the tasks already done. Each event it has applied is published to its observers (`observers`): the
    display, the progress record, the kept rows."""

    def __init__(
        self,
        run_dir: Path,
        manifest: dict[str, Any],
        plan: Plan,
        resumed: tuple[dict[str, dict[str, int]], dict[str, dict[str, Any]]],
        journal: JournalWriter,
        observers: list[Observer],
    ):
        self.run_dir, self.manifest, self.journal, self.observers = run_dir, manifest, journal, observers
        self.counts, self.hashes = resumed  # running task label -> file -> rows written, and their running SHA-256
        self.checkpointed = set(self.counts)  # tasks with a checkpoint file (a resumed one's, or one written here)
        self.rank = plan.rank
        self.logs: dict[str, CsvLog] = {}
        self.blocks: dict[str, array] = {}  # file -> (task's rank, byte offset, length) per append, flat
        self.saved = time.monotonic()  # when the manifest was last written
        self.open(EPISODES_CSV, (*plan.prefix, *EPISODE_COLUMNS))  # prefix: ("point",) in a sweep
        self.open(EVALS_CSV, (*plan.prefix, *EVAL_COLUMNS))

    def begin(self, plan: Plan, starts: dict[Task, tuple[int, bytes] | None]) -> None:
        """Tasks about to run (from their checkpoints, or their start; every other task of the plan is finished);
        the observers learn what is done."""
        self.rank = plan.rank
        finished = [t for t in plan.tasks if t not in starts]
        resumed = sum(s[0] for s in starts.values() if s is not None)
        done = plan.work(finished)[1] + resumed
        for o in self.observers:
            o.begin(plan, {t.label for t in finished}, done)

    def save_manifest(self) -> None:
        """The manifest written whole, recording the journal as it is on the disk: rows and lines fsynced first."""
        for log in self.logs.values():
            log.sync()
        self.journal.sync()
        self.manifest["journal"] = self.journal.record()
        write_manifest(self.run_dir, self.manifest)
        self.saved = time.monotonic()

    def note(self, event: Warmed) -> None:
        """An event of no task: a worker's kernels are ready (compiled, or loaded from the cache)."""
        kernels = self.manifest.setdefault("kernels", {"seconds": 0.0, "compile_seconds": 0.0, "processes": 0})
        kernels["seconds"] = round(max(kernels["seconds"], event.seconds), 3)
        kernels["compile_seconds"] = round(max(kernels["compile_seconds"], event.compile_seconds), 3)
        kernels["processes"] += 1
        for o in self.observers:
            o.ready(event)

    def ended(self, status: str, failure: str | None) -> None:
        """The run ended (its manifest says how): the observers learn it."""
        for o in self.observers:
            o.ended(status, failure)

    def open(self, name: str, columns: tuple[str, ...]) -> CsvLog:
        if name not in self.logs:
            if name not in self.manifest["files"]:
                self.manifest["files"][name] = list(columns)
                self.save_manifest()  # a file's header is recorded before its first row
            self.logs[name] = CsvLog(self.run_dir / name, columns)
        return self.logs[name]

    def handle(self, task: Task, event: Event) -> None:
        """Apply one event of a task to the folder, then tell the observers."""
        rows, hashes = self.counts.setdefault(task.label, {}), self.hashes.setdefault(task.label, {})
        if isinstance(event, Rows):
            offset, length = self.open(event.file, event.columns).append(event.text)
            self.blocks.setdefault(event.file, array("q")).extend((self.rank[task], offset, length))
            rows[event.file] = rows.get(event.file, 0) + event.count
            hashes.setdefault(event.file, hashlib.sha256()).update(event.text.encode("utf-8"))
        elif isinstance(event, Checkpoint):
            for log in self.logs.values():
                log.sync()
            path = checkpoint_path(self.run_dir, task.label)
            write_checkpoint(path, task.label, event.episodes, dict(rows), digests(hashes), event.state)
            self.checkpointed.add(task.label)
            moment("checkpoint written")
        elif isinstance(event, Done):
            self.journal.append(task.label, rows, digests(hashes), event.timing)
            del self.counts[task.label], self.hashes[task.label]
            if time.monotonic() - self.saved >= MANIFEST_SECONDS:  # see MANIFEST_SECONDS
                self.save_manifest()
            if task.label in self.checkpointed:
                self.checkpointed.discard(task.label)
                checkpoint_path(self.run_dir, task.label).unlink(missing_ok=True)
            moment("task done")
        else:  # pragma: no cover - a programming error
            raise TypeError(f"not an event: {event!r}")
        for o in self.observers:
            o.applied(task, event)

    def close(self) -> None:
        for log in (*self.logs.values(), self.journal):
            try:
                log.close()
            except OSError:
                pass


def digests(hashes: dict[str, Any]) -> dict[str, str]:
    """The SHA-256 so far of a task's rows in each file (the hash objects go on with later rows)."""
    return {name: h.hexdigest() for name, h in hashes.items()}
