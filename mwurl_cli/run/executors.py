"""Where tasks run. An executor runs jobs (config, task, checkpoint to start from) and hands each job's events, in
order, to `handle(job index, event)` in the main process, where the one writer applies them; an event of no job
(a process's kernels are ready, `task_loop.Warmed`) comes with index -1.

Two local executors: `Here` (this process, one task after the other: one job at a time, or a person's session)
and `Processes` (worker processes, see `pool`); and `cluster.Cluster` (Dask). A signal stops any of them between
events (see `signals`). Every process that runs tasks first warms up the kernels of their methods (see
`task_loop.warm_up`), so that compiling is a phase of its own, outside every task's time.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from mwurl_cli import signals
from mwurl_cli.config.load import Config
from mwurl_cli.config.plan import Plan, Task
from mwurl_cli.errors import MwurlError
from mwurl_cli.run.pool import run_pool
from mwurl_cli.run.task_loop import Emit, Event, Pace, Rater, representatives, run_task, warm_up
from mwurl_cli.trace import moment

Job = tuple[Config, Task, tuple[int, bytes] | None, Pace]
Handle = Callable[[int, Event], None]


class Executor(Protocol):
    def connect(self) -> None:
        """Reach what the tasks will run on (a cluster's scheduler) before any folder is made; local ones have
        nothing to reach."""

    def describe(self) -> dict[str, Any]:
        """What ran the tasks, for the manifest: {"kind": "here" | "processes" | "dask", ...}."""

    def run(self, jobs: list[Job], handle: Handle) -> None: ...

    def close(self) -> None:
        """Let go of what runs outlast (a cluster's connection); local executors hold nothing between runs."""


@dataclass
class Here:
    """Every job in this process, in order; `rater` rates the tasks a person rates."""

    rater: Rater | None = None
    warmed: bool = False

    def connect(self) -> None:
        pass

    def describe(self) -> dict[str, Any]:
        return {"kind": "here", "workers": 1}

    def close(self) -> None:
        pass

    def run(self, jobs: list[Job], handle: Handle) -> None:
        if jobs and not self.warmed:
            signals.check()
            moment("kernels")
            handle(-1, warm_up(representatives(jobs)))
            self.warmed = True
        for i, (config, task, start, pace) in enumerate(jobs):
            signals.check()
            moment("task")

            def emit(event: Event, i: int = i) -> None:
                handle(i, event)
                signals.check()  # between kernel calls: the rows of this chunk are written

            run_task(config, task, emit, start, self.rater, pace)


@dataclass
class Processes:
    """Jobs in `workers` spawned processes, each job whole in one of them; each worker warms up the kernels of
    every method of the jobs before its first. The configs go to each worker once, with its warm-up; a job names
    its config by number (a config of 100,000 seeds is not pickled 100,000 times)."""

    workers: int

    def connect(self) -> None:
        pass

    def describe(self) -> dict[str, Any]:
        return {"kind": "processes", "workers": self.workers}

    def close(self) -> None:
        pass

    def run(self, jobs: list[Job], handle: Handle) -> None:
        numbers: dict[int, int] = {}  # id of a config -> its number
        configs: list[Config] = []
        for config, *_ in jobs:
            if id(config) not in numbers:
                numbers[id(config)] = len(configs)
                configs.append(config)
        numbered = [(numbers[id(config)], *rest) for config, *rest in jobs]
        prelude = (_warm, (representatives(jobs), configs))
        run_pool(_work, numbered, self.workers, handle, kind=lambda job: _kind(job[1]), prelude=prelude)


def choose_executor(options: Any, plan: Plan) -> Executor:
    """Where `options` (`runner.RunOptions`) send the plan's tasks: --cluster ADDRESS (a Dask cluster, see
    `cluster`) where given, else --jobs N on this machine: N processes (default: one per core), here when one, or
    when a person rates (a person at this terminal is one, so a session runs its tasks one after the other)."""
    if options.jobs is not None and options.jobs < 1:
        raise MwurlError(f"--jobs {options.jobs}: must be at least 1")
    rated = plan.rated()
    if options.cluster is not None and not options.cluster.strip():
        raise MwurlError(
            f"--cluster {options.cluster!r}: give an address (tcp://host:port, a scheduler file or local:N), or "
            "leave --cluster out to run here"
        )
    if options.cluster:
        if rated:
            raise MwurlError(
                f"--cluster {options.cluster}: a person rates a method of this config; run it here, not on a cluster"
            )
        from mwurl_cli.run.cluster import Cluster

        return Cluster(options.cluster)
    n = 1 if rated else max(1, min(options.jobs or os.cpu_count() or 1, len(plan.tasks)))
    return Here(options.rater if rated else None) if n == 1 else Processes(n)


#: In a worker process: the configs of its jobs, by number (set by its warm-up, `_warm`).
_CONFIGS: list[Config] = []


def _work(job: tuple[int, Task, tuple[int, bytes] | None, Pace], emit: Emit) -> None:
    """One job in a worker process."""
    number, task, start, pace = job
    run_task(_CONFIGS[number], task, emit, start, pace=pace)


def _warm(prelude: tuple[list[tuple[Config, Task]], list[Config]], emit: Emit) -> None:
    """A worker's warm-up, before its first job; it keeps the configs its jobs name."""
    jobs, configs = prelude
    _CONFIGS[:] = configs
    emit(warm_up(jobs))


def _kind(task: Task) -> tuple:
    """Tasks that take about as long as each other: a sweep point's method on a maze, any seed. Narrower than the
    cluster's grouping (method and maze, across points, by their mean): a task handed ahead on the strength of the
    last one's time must be like it, since a swept key (episodes, max_steps) can make one point's tasks long."""
    return task.point, task.method, str(task.maze)
