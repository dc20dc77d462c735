"""What the one writer tells of each event it has applied to the folder: the observers of a run. Three watch every
run: the progress display (`Shown`, a person's), the folder's progress record (`record.ProgressRecord`, for read-only
readers) and the rows kept for the run's summary (`KeptRows`). None of them changes the folder's rows."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from mwurl_cli.config.plan import Plan, Task
from mwurl_cli.folder.layout import EPISODES_CSV, EVALS_CSV
from mwurl_cli.run.task_loop import Done, Event, Rows, Warmed


class Observer(Protocol):
    """A watcher of a run: `begin` when a stage starts (again for a sweep's test stage), `ready` when a process's
    kernels are ready, `applied` after each event of a task was written, `ended` once, however the run ends."""

    def begin(self, plan: Plan, finished: set[str], episodes_done: int) -> None: ...

    def ready(self, event: Warmed) -> None: ...

    def applied(self, task: Task, event: Event) -> None: ...

    def ended(self, status: str, failure: str | None) -> None: ...


class Progress(Protocol):
    """What a progress display is told: the work in all and what is already done (`start`, again for a sweep's
    test stage), that a process's kernels are ready (`ready`), and each event of a task: `progress(task, kind, n)`
    with kind "episodes" (n episodes finished), "evals", "rows" (a method's log), "checkpoint" or "done" (n = 0)."""

    def start(self, tasks: int, episodes: int, done_tasks: int, done_episodes: int, session: bool = False) -> None:
        """`session`: a person rates some task at this terminal."""

    def ready(self, event: Warmed) -> None: ...

    def __call__(self, task: Task, kind: str, n: int) -> None: ...


class Shown:
    """A progress display (`Progress`) as an observer; a plain callable progress(task, kind, n) is told the events
    alone."""

    def __init__(self, progress: Progress | Callable[[Task, str, int], None]):
        self.progress, self.full = progress, hasattr(progress, "start")

    def begin(self, plan: Plan, finished: set[str], episodes_done: int) -> None:
        if self.full:
            tasks, episodes = plan.work()
            self.progress.start(tasks, episodes, len(finished), episodes_done, session=plan.rated())

    def ready(self, event: Warmed) -> None:
        if self.full:
            self.progress.ready(event)

    def applied(self, task: Task, event: Event) -> None:
        if isinstance(event, Rows):
            self.progress(task, {EPISODES_CSV: "episodes", EVALS_CSV: "evals"}.get(event.file, "rows"), event.episodes)
        else:
            self.progress(task, "done" if isinstance(event, Done) else "checkpoint", 0)

    def ended(self, status: str, failure: str | None) -> None:
        pass


#: The most rows (about 40 bytes each) and tasks (about 2 KB of Python objects each) whose columns are kept in
#: memory for the summary; a larger run's summary reads its folder back instead, which at these sizes takes about
#: as long as keeping them did (polars reads a million rows in about 0.3 s).
KEPT_ROWS, KEPT_TASKS = 1_000_000, 5_000


class KeptRows:
    """episodes.csv's and evals.csv's numeric columns as the tasks sent them, for the summary of a run made whole in
    one command without reading its folder back (`tables`); nothing past KEPT_ROWS rows."""

    def __init__(self) -> None:
        #: file -> task -> its chunks of numeric columns
        self.values: dict[str, dict[Task, list[dict[str, Any]]]] | None = {EPISODES_CSV: {}, EVALS_CSV: {}}
        self.kept = 0

    def begin(self, plan: Plan, finished: set[str], episodes_done: int) -> None:
        pass

    def ready(self, event: Warmed) -> None:
        pass

    def applied(self, task: Task, event: Event) -> None:
        if not isinstance(event, Rows) or event.values is None or self.values is None:
            return
        self.values[event.file].setdefault(task, []).append(event.values)
        self.kept += event.count
        if self.kept > KEPT_ROWS or len(self.values[event.file]) > KEPT_TASKS:
            self.values = None  # too long a run to hold: its summary reads the folder

    def ended(self, status: str, failure: str | None) -> None:
        pass

    def tables(self, plan: Plan) -> dict[str, dict[str, np.ndarray]] | None:
        """episodes.csv and evals.csv as `csvs.read_csv` would read them back (every task must have run whole
        here): the same columns and values, tasks in plan order; None when the run was too long to keep them."""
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
