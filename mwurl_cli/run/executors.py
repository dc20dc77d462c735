"""Where tasks run. An executor runs jobs (config, task, checkpoint to start from) and hands each job's events,
in order, to `handle(job index, event)` in the main process, where the one writer applies them.

Two local executors: `Here` (this process, one task after the other: one job at a time, or a person's session)
and `Processes` (worker processes, see `pool`). A signal stops either between events (see `signals`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from mwurl_cli import signals
from mwurl_cli.config import Config
from mwurl_cli.errors import MwurlError
from mwurl_cli.run.plan import Task
from mwurl_cli.run.pool import run_pool
from mwurl_cli.run.task_loop import Emit, Event, Rater, run_task

Job = tuple[Config, Task, tuple[int, bytes] | None]
Handle = Callable[[int, Event], None]


class Executor(Protocol):
    def run(self, jobs: list[Job], handle: Handle) -> None: ...

    def close(self) -> None:
        """Let go of what runs outlast (a cluster's connection); local executors hold nothing between runs."""


@dataclass
class Here:
    """Every job in this process, in order; `rater` rates the tasks a person rates."""

    rater: Rater | None = None

    def close(self) -> None:
        pass

    def run(self, jobs: list[Job], handle: Handle) -> None:
        for i, (config, task, start) in enumerate(jobs):
            signals.check()

            def emit(event: Event, i: int = i) -> None:
                handle(i, event)
                signals.check()  # between kernel calls: the rows of this chunk are written

            run_task(config, task, emit, start, self.rater)


@dataclass
class Processes:
    """Jobs in `workers` spawned processes, each job whole in one of them."""

    workers: int

    def close(self) -> None:
        pass

    def run(self, jobs: list[Job], handle: Handle) -> None:
        run_pool(_work, jobs, self.workers, handle, kind=lambda job: _kind(job[1]))


def local(jobs: int | None, n_tasks: int, rater: Rater | None) -> Executor:
    """--jobs N on this machine: N processes (default: one per core), here when one, or when a person rates (a
    person at this terminal is one, so a session runs its tasks one after the other)."""
    n = 1 if rater else max(1, min(jobs or os.cpu_count() or 1, n_tasks))
    return Here(rater) if n == 1 else Processes(n)


def executor(jobs: int | None, n_tasks: int, rater: Rater | None, cluster: str | None = None) -> Executor:
    """--cluster ADDRESS (a Dask cluster, see `cluster`) where given, else `local`."""
    if cluster:
        if rater is not None:
            raise MwurlError(
                f"--cluster {cluster}: a person rates a method of this config; run it here, not on a cluster"
            )
        from mwurl_cli.run.cluster import Cluster

        return Cluster(cluster)
    return local(jobs, n_tasks, rater)


def _work(job: Job, emit: Emit) -> None:
    """One job in a worker process."""
    config, task, start = job
    run_task(config, task, emit, start)


def _kind(task: Task) -> tuple:
    """Tasks that take about as long as each other: a sweep point's method on a maze, any seed. Narrower than the
    cluster's grouping (method and maze, across points, by their mean): a task handed ahead on the strength of the
    last one's time must be like it, since a swept key (episodes, max_steps) can make one point's tasks long."""
    return task.point, task.method, str(task.maze)
