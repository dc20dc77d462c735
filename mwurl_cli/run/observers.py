"""What the one writer tells of each event it has applied to the folder: the observers of a run. Two watch a run:
the progress display (`Shown`, a person's) and the folder's progress record (`record.ProgressRecord`, for read-only
readers). Neither changes the folder's rows."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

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
