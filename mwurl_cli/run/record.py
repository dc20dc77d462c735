"""What the writer keeps for the folder's progress record (`folder.progress`): tasks finished, running and left per
stage, episodes and rows, the last event, an estimate of the time left, and for a sweep the best point so far on
the tuning seeds. It is kept beside the writer's own bookkeeping and never read back by it."""

from __future__ import annotations

import csv
import threading
import time
from typing import Any

import numpy as np

from mwurl_cli.config.plan import Plan, Task
from mwurl_cli.config.sweep import shown_value
from mwurl_cli.folder.layout import EVALS_CSV
from mwurl_cli.folder.progress import HEARTBEAT_SECONDS, RECORD_SECONDS, write_progress
from mwurl_cli.run.task_loop import Done, Event, Rows, Warmed


class ProgressRecord:
    """The progress of one command's run of a folder (a resume starts its own): an observer of the writer (see
    `observers.Observer`)."""

    def __init__(self, run_dir: Any, command: str):
        self.run_dir, self.command = run_dir, command
        self.started, self.written = time.time(), 0.0
        self.clock_started: float | None = None  # when the kernels were ready: the estimate's clock
        self.plan: Plan | None = None
        #: per stage ("run"; a sweep's "tune" and "test"): its tasks, and those finished; the running tasks' stages
        self.totals: dict[str, int] = {}
        self.finished: dict[str, int] = {}
        self.running: dict[str, str] = {}
        self.episodes_total, self.episodes_done, self.episodes_then = 0, 0, 0
        self.last, self.failure, self.status = "", None, "running"
        self.values: dict[Task, list[float]] = {}  # a tuning task's exact values at its evaluation points
        self.scores: dict[tuple, list[float]] = {}  # (point, method, maze) -> its finished seeds' scores
        self.lock = threading.Lock()  # the heartbeat writes from a thread of its own
        self.beating: threading.Event | None = None

    def begin(self, plan: Plan, finished: set[str], episodes_done: int) -> None:
        self.plan, self.totals, self.finished = plan, {}, {}
        for task in plan.tasks:  # once per stage: the counts go on from here (see `_stages`)
            stage = self._stage(task)
            self.totals[stage] = self.totals.get(stage, 0) + 1
            self.finished[stage] = self.finished.get(stage, 0) + (task.label in finished)
        self.episodes_total, self.episodes_done = plan.work()[1], episodes_done
        self.episodes_then = episodes_done
        self.write(force=True)
        if self.beating is None:
            self.beating = threading.Event()
            threading.Thread(target=self._heartbeat, args=(self.beating,), name="mwurl-progress", daemon=True).start()

    def _heartbeat(self, stop: threading.Event) -> None:
        """Rewrite the record at least every HEARTBEAT_SECONDS while the run lives (compiling, a long evaluation),
        so that a reader can tell a live writer from one that is gone (see `folder.progress.freshness`)."""
        while not stop.wait(HEARTBEAT_SECONDS / 2):
            if time.time() - self.written >= HEARTBEAT_SECONDS:
                self.write(force=True)

    def ready(self, event: Warmed) -> None:
        if self.clock_started is None:
            self.clock_started, self.episodes_then = time.monotonic(), self.episodes_done

    def applied(self, task: Task, event: Event) -> None:
        if isinstance(event, Rows):
            self._rows(task, event)
        elif isinstance(event, Done):
            self._done(task)

    def _rows(self, task: Task, event: Rows) -> None:
        self.running[task.label] = self._stage(task)
        self.episodes_done += event.episodes
        if event.episodes:
            self.last = f"{task.label}: {event.episodes} more episodes written"
        if event.file == EVALS_CSV and self._tuning(task):  # the value follows the key and the episode
            k = len(task.key) + 1
            self.values.setdefault(task, []).extend(float(row[k]) for row in csv.reader(event.text.splitlines()))
        self.write()

    def _done(self, task: Task) -> None:
        stage = self.running.pop(task.label, None) or self._stage(task)
        self.finished[stage] = self.finished.get(stage, 0) + 1
        self.last = f"{task.label} done"
        if task in self.values:
            values = self.values.pop(task)
            score = float(np.mean(values)) if self._metric() == "auc" else values[-1]
            self.scores.setdefault((task.point, task.method, task.maze.stem), []).append(score)
        self.write()

    def ended(self, status: str, failure: str | None) -> None:
        """The run ended (complete, interrupted, failed): no task runs any more, and the heartbeat stops."""
        if self.beating is not None:
            self.beating.set()
        self.failure, self.running, self.status = failure, {}, status
        self.write(force=True)

    def write(self, force: bool = False) -> None:
        with self.lock:
            now = time.time()
            if not force and now - self.written < RECORD_SECONDS:
                return
            self.written = now
            write_progress(self.run_dir, self._record(self.status, now))

    def _record(self, status: str, now: float) -> dict[str, Any]:
        stages = self._stages()
        record: dict[str, Any] = {
            "status": status,
            "command": self.command,
            "started": self.started,
            "elapsed": round(now - self.started, 3),
            "eta": self._eta(),
            "stages": stages,
            "episodes": {"total": self.episodes_total, "done": self.episodes_done},
            "last": self.last,
            "failure": self.failure,
        }
        if status == "running" and self.clock_started is None:  # no process has its kernels ready yet
            record["phase"] = "starting the workers and compiling or loading the kernels"
        if self.scores:
            record["best"] = self._best()
        return record

    def _stages(self) -> dict[str, dict[str, int]]:
        """Tasks finished, running and left: one stage ("run"), or a sweep's "tune" and (once selected) "test"."""
        out: dict[str, dict[str, int]] = {}
        running = list(self.running.values())
        for stage, total in self.totals.items():
            done, now = self.finished.get(stage, 0), running.count(stage)
            out[stage] = {"total": total, "finished": done, "running": now, "left": total - done - now}
        return out

    def _stage(self, task: Task) -> str:
        return "run" if task.point is None else self._phase(task)

    def _eta(self) -> float | None:
        """Seconds left at the rate of the episodes done since the kernels were ready (None before any)."""
        if self.clock_started is None or self.episodes_done <= self.episodes_then:
            return None
        rate = (self.episodes_done - self.episodes_then) / max(time.monotonic() - self.clock_started, 1e-9)
        return round(max(self.episodes_total - self.episodes_done, 0) / rate, 1)

    def _phase(self, task: Task) -> str:
        return self.plan.config.points[task.point].phase

    def _tuning(self, task: Task) -> bool:
        return task.point is not None and self._phase(task) == "tune" and self._metric() is not None

    def _metric(self) -> str | None:
        select = (self.plan.config.sweep or {}).get("select") if self.plan else None
        return select.get("metric", "auc") if isinstance(select, dict) else None

    def _best(self) -> list[dict[str, Any]]:
        """Each (method, maze)'s best tuning point so far by the sweep's metric (mean over its finished seeds)."""
        best: dict[tuple[str, str], dict[str, Any]] = {}
        for (point, method, maze), scores in sorted(self.scores.items()):
            mean = float(np.mean(scores))
            if (method, maze) not in best or mean > best[method, maze]["score"]:
                values = ", ".join(f"{k}={shown_value(v)}" for k, v in self.plan.config.points[point].values)
                best[method, maze] = {
                    "method": method,
                    "maze": maze,
                    "point": point,
                    "values": values,
                    "score": mean,
                    "seeds": len(scores),
                    "metric": self._metric(),
                }
        return list(best.values())
