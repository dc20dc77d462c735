"""What a run shows while it works: a rich progress bar on a terminal, plain lines otherwise, nothing in a session.

Every display is told the work in all and what is already done (`start`: a resumed run begins where it stopped),
when the kernels are ready (`ready`: compiling them is a phase of its own, and the time estimate starts after it),
and each task's events (`__call__`, see `run.observers.Progress`).
"""

from __future__ import annotations

import sys
import time
from typing import Any

import typer

from mwurl_cli.model.jit import cache_folder, cache_is_warm

PREPARING_COLD = "compiling kernels (first run only; cached after it)"
PREPARING_WARM = "loading kernels"


def preparing() -> str:
    """What the display says before the kernels are ready."""
    return PREPARING_WARM if cache_is_warm() else PREPARING_COLD


def ready_line(event: Any) -> str | None:
    """The line said once the kernels are ready, where compiling them took long enough to mention."""
    if event.compile_seconds < 1.0:
        return None
    return f"compiled the kernels in {event.seconds:.1f} s; later runs load them from {cache_folder()}"


#: Off a terminal, a line per finished task where there are at most this many, else a line per percent of them (and
#: at least every LINE_SECONDS while tasks finish): a log of a 100,000-task study stays about 100 lines long.
EVERY_TASK, LINE_SECONDS = 100, 10.0


class Plain:
    """Progress as plain lines on stderr, for output that is not a terminal."""

    def __init__(self) -> None:
        self.n_tasks, self.done, self.said = 0, 0, False
        self.shown, self.shown_at = 0, time.monotonic()  # the count of the last line, and when it was said

    def start(self, tasks: int, episodes: int, done_tasks: int, done_episodes: int) -> None:
        self.n_tasks, self.done = tasks, done_tasks
        if not self.said and not cache_is_warm():  # loading cached kernels takes a moment: not worth a line
            self.said = True
            typer.echo(f"[kernels] {PREPARING_COLD} ...", err=True)  # plain progress lines begin with [

    def ready(self, event: Any) -> None:
        line = ready_line(event)
        if line and self.said:
            typer.echo(f"[kernels] {line}", err=True)
        self.said = False  # one line per run, however many workers warm up

    def __call__(self, task: Any, kind: str, n: int) -> None:
        if kind != "done":
            return
        self.done += 1
        step = 1 if self.n_tasks <= EVERY_TASK else self.n_tasks / 100
        late = time.monotonic() - self.shown_at >= LINE_SECONDS
        if self.done - self.shown >= step or late or self.done == self.n_tasks:
            self.shown, self.shown_at = self.done, time.monotonic()
            typer.echo(f"[{self.done}/{self.n_tasks}] {task.label} done", err=True)

    def stop(self) -> None:
        pass


class Quiet(Plain):
    """No progress display: a person is answering questions on this terminal."""

    def start(self, tasks: int, episodes: int, done_tasks: int, done_episodes: int) -> None:
        pass

    def ready(self, event: Any) -> None:
        pass

    def __call__(self, task: Any, kind: str, n: int) -> None:
        pass


class Bar:
    """A rich progress bar over every episode of the run; its clock (elapsed, time left) starts once the kernels
    are ready, so compiling them is shown as a phase of its own and does not skew the estimate."""

    def __init__(self) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.n_tasks, self.done, self.id, self.timing = 0, 0, None, False
        self.bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("episodes"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            transient=False,
        )
        self.bar.start()

    def start(self, tasks: int, episodes: int, done_tasks: int, done_episodes: int) -> None:
        self.n_tasks, self.done = tasks, done_tasks
        if self.id is None:
            self.id = self.bar.add_task(preparing(), total=episodes, completed=done_episodes, start=False)
        else:  # a sweep's test stage: the same bar, its total as it now is
            self.bar.update(self.id, total=episodes, completed=done_episodes, description=self._runs())

    def ready(self, event: Any) -> None:
        if self.timing or self.id is None:
            return
        line = ready_line(event)
        if line:
            self.bar.console.print(line, style="grey50")
        self._start_clock()

    def _start_clock(self) -> None:
        self.timing = True
        self.bar.update(self.id, description=self._runs())
        self.bar.start_task(self.id)

    def _runs(self) -> str:
        return f"{self.done}/{self.n_tasks} runs"

    def __call__(self, task: Any, kind: str, n: int) -> None:
        if self.id is None:
            return
        if not self.timing:  # a cluster's workers warm up on their own: the first event starts the clock
            self._start_clock()
        if kind == "episodes":
            self.bar.advance(self.id, n)
        elif kind == "done":
            self.done += 1
            self.bar.update(self.id, description=self._runs())

    def stop(self) -> None:
        self.bar.stop()


class Display:
    """The display of a run, chosen when the run starts (`start`): a rich bar on a terminal, plain lines otherwise,
    nothing while a person rates at this terminal (a resumed folder says only then whether it is a session)."""

    def __init__(self) -> None:
        self.shown: Bar | Plain | None = None

    def start(self, tasks: int, episodes: int, done_tasks: int, done_episodes: int, session: bool = False) -> None:
        if self.shown is None:
            self.shown = Quiet() if session else Bar() if sys.stderr.isatty() else Plain()
        self.shown.start(tasks, episodes, done_tasks, done_episodes)

    def ready(self, event: Any) -> None:
        if self.shown is not None:
            self.shown.ready(event)

    def __call__(self, task: Any, kind: str, n: int) -> None:
        if self.shown is not None:
            self.shown(task, kind, n)

    def stop(self) -> None:
        if self.shown is not None:
            self.shown.stop()

    @property
    def session(self) -> bool:
        return isinstance(self.shown, Quiet)
