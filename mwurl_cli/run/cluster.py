"""Tasks on a Dask cluster (the optional extra: pip install 'mwurl[dask]'), selected by `--cluster ADDRESS`:
`tcp://host:port` (a running scheduler), a scheduler file (`scheduler.json`, as `dask scheduler
--scheduler-file` writes it) or `local:N` (a LocalCluster of N worker processes that mwurl starts and closes).

The client is the only writer. What it submits is a *unit*: one or more jobs (config, task, checkpoint to start
from) with the text of their mazes, so workers need no shared filesystem (see `plan.SUPPLIED`). A worker runs the
unit's jobs one after the other and sends back each job's events (rows, checkpoints, timing), which this process
hands to the folder's writer as it would a local worker's, in order.

- Grouping: tasks shorter than about GROUP_SECONDS are sent several to a unit. The size of a unit is chosen from
  what the tasks of the same method and maze took so far on the workers (their compute, Python included): the
  first ones go alone, later ones in groups of about GROUP_SECONDS / (mean seconds per task), consecutive in plan
  order (the same method and maze, seeds and sweep points in turn). A unit holds no more than its share of what
  is left (so that every worker stays busy to the end), and at most twice as many units as the cluster has
  threads are out at once, so a unit's size is decided late, from what is known by then.
- Segments: a worker returns after about SEGMENT_SECONDS. A task still running then stops at its next checkpoint
  and is submitted again from it (jobs of its unit not started are put back), so a long task's rows and
  checkpoints reach the folder while it runs, each checkpoint after the rows it covers, and a stopped client loses
  at most a segment of a task. Its timing adds up its segments.
- A unit lost with its worker is run again (`retries`): its events were never written, so no row is written
  twice. Each unit's key names the run, the unit and its first task. Before anything is submitted the workers'
  mwurl, numba and numpy versions are compared with this process's: a cluster that would compute other numbers is
  refused.
"""

from __future__ import annotations

import json
import logging
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable
from concurrent.futures import CancelledError
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mwurl_cli import signals
from mwurl_cli.errors import MwurlError
from mwurl_cli.trace import moment

#: How often a unit lost with its worker is run again before the run stops.
RETRIES = 3
#: Seconds to wait for a scheduler that does not answer, and for a LocalCluster's workers to start.
CONNECT_SECONDS, LOCAL_SECONDS = 5, 120
#: Short tasks are grouped into units of about this many seconds of work (see the module).
GROUP_SECONDS = 1.0
#: A worker returns what it has done after about this many seconds; a longer task goes on from its checkpoint.
SEGMENT_SECONDS = 5.0


class ClusterLost(MwurlError):
    """The scheduler went away while tasks were running."""


class _Pause(Exception):
    """A task reached a checkpoint after its unit's segment: it stops there and goes on in another unit."""


def versions() -> dict[str, str]:
    import numba
    import numpy

    from mwurl_cli import __version__

    return {"mwurl": __version__, "numba": numba.__version__, "numpy": numpy.__version__}


#: What a worker reports of itself (an alias, so that it is the worker's own whatever this process's `versions`).
_worker_versions = versions


def _remote(unit: tuple[list[Any], dict[str, str], float]) -> list[tuple[list[Any], Any, float]]:
    """A unit on a worker: per job run, (its events, the checkpoint it paused at or None, its seconds); jobs after
    the segment's end are not started (the list is shorter)."""
    from mwurl_cli.config import plan
    from mwurl_cli.run.task_loop import run_task

    jobs, texts, segment = unit
    plan.SUPPLIED.update(texts)
    deadline, out = time.perf_counter() + segment, []
    for config, task, start, pace in jobs:
        if out and time.perf_counter() > deadline:
            break
        t0, kept = time.perf_counter(), _Kept(deadline)
        try:
            run_task(config, task, kept, start, pace=pace)
        except _Pause:
            out.append((kept.sent(), kept.events[kept.last], time.perf_counter() - t0))
            break
        out.append((kept.sent(ended=True), None, time.perf_counter() - t0))
    return out


class _Kept:
    """A job's events on a worker. Of its checkpoints only the last is sent, and none when the job ended (each
    supersedes the one before); a checkpoint after `deadline` pauses the job there (`_Pause`)."""

    def __init__(self, deadline: float):
        from mwurl_cli.run.task_loop import Checkpoint

        self.events: list[Any] = []
        self.last: int | None = None
        self.deadline, self.checkpoint = deadline, Checkpoint

    def __call__(self, event: Any) -> None:
        if not isinstance(event, self.checkpoint):
            self.events.append(event)
            return
        if self.last is not None:
            self.events[self.last] = None
        self.last = len(self.events)
        self.events.append(event)
        if time.perf_counter() > self.deadline:
            raise _Pause

    def sent(self, ended: bool = False) -> list[Any]:
        if ended and self.last is not None:
            self.events[self.last] = None
        return [e for e in self.events if e is not None]


@dataclass
class Cluster:
    """The executor of `--cluster ADDRESS` (see the module): connected by `connect` (before a folder is made), and
    to the same cluster for every `run` (a sweep's test stage) until `close`."""

    address: str
    client: Any = None
    local: Any = None  # the LocalCluster of local:N

    def connect(self) -> None:
        if self.client is not None:
            return
        self.client, self.local = waited(lambda: connect(self.address), _deadline(self.address), self.address)
        try:
            waited(lambda: check_versions(self.client, self.address), CONNECT_SECONDS * 4, self.address)
        except BaseException:
            self.close()
            raise

    def describe(self) -> dict[str, Any]:
        """The scheduler, its dashboard and its workers (as they were when the run started)."""
        info = self.client.scheduler_info() if self.client is not None else {}
        return {
            "kind": "dask",
            "address": self.address,
            "scheduler": info.get("address", ""),
            "dashboard": self.client.dashboard_link if self.client is not None else "",
            "workers": len(info.get("workers", {})),
        }

    def run(self, jobs: list[Any], handle: Any) -> None:
        self.connect()
        units = None
        try:
            units = _Units(self.client, jobs, handle, self.address)
            units.run()
        except BaseException:
            if units is not None:
                self.client.cancel(list(units.out))
            raise

    def close(self) -> None:
        client, local, self.client, self.local = self.client, self.local, None, None
        if client is not None:
            client.close()
        if local is not None:
            local.close()


class _Units:
    """Jobs submitted as units and their events handed on as units finish (see the module); a signal is looked at
    twice a second."""

    def __init__(self, client: Any, jobs: list[Any], handle: Any, address: str):
        self.client, self.jobs, self.handle, self.address = client, list(jobs), handle, address
        self.queue = deque(range(len(jobs)))  # job indices not yet submitted (or put back), in plan order
        self.out: dict[Any, list[int]] = {}  # future -> its jobs
        self.took: dict[Any, list[float]] = {}  # (method, maze) -> [tasks finished, their seconds]
        self.carried: dict[int, dict[str, float]] = {}  # job -> timing of its earlier segments
        self.run_id, self.serial, self.threads, self.asked = uuid.uuid4().hex[:8], 0, 1, 0.0
        self.texts = _texts(jobs)

    def run(self) -> None:
        from distributed import wait

        while self.queue or self.out:
            signals.check()
            self.submit()
            try:
                done, _ = wait(list(self.out), timeout=0.5, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            except CancelledError as e:  # mwurl cancels only when it stops: the scheduler dropped them
                raise self.lost(e) from None
            for future in done:
                self.finished(future)

    def lost(self, e: BaseException) -> ClusterLost:
        """A lost connection (OSError, TimeoutError) or tasks the scheduler cancelled when it lost this client."""
        return ClusterLost(f"--cluster {self.address}: the cluster was lost ({type(e).__name__})")

    def submit(self) -> None:
        if time.monotonic() - self.asked > 2:  # workers come and go (an adaptive cluster)
            self.threads, self.asked = max(1, sum(self.client.nthreads().values())), time.monotonic()
        while self.queue and len(self.out) < 2 * self.threads:
            first = self.queue.popleft()
            unit = [first]
            size = self.size(first)
            while self.queue and len(unit) < size and _kind(self.jobs[self.queue[0]]) == _kind(self.jobs[first]):
                unit.append(self.queue.popleft())
            mazes = {str(self.jobs[i][1].maze) for i in unit}
            payload = (
                [self.jobs[i] for i in unit],
                {m: t for m, t in self.texts.items() if m in mazes},
                SEGMENT_SECONDS,
            )
            self.serial += 1
            key = f"mwurl-{self.run_id}-{self.serial}-{self.jobs[first][1].label}"
            self.out[self.client.submit(_remote, payload, key=key, retries=RETRIES, pure=False)] = unit

    def size(self, first: int) -> int:
        """How many jobs of this kind the next unit holds: about GROUP_SECONDS of them, at most a fair share of
        the jobs left, one while none has finished."""
        count, seconds = self.took.get(_kind(self.jobs[first]), (0, 0.0))
        if not count:
            return 1
        share = -(-len(self.queue) // (2 * self.threads)) + 1
        return max(1, min(int(GROUP_SECONDS / max(seconds / count, 1e-6)), share))

    def finished(self, future: Any) -> None:
        from distributed import KilledWorker

        from mwurl_cli.run.task_loop import Done

        unit = self.out.pop(future)
        try:
            results = future.result()
        except (OSError, TimeoutError, CancelledError) as e:
            raise self.lost(e) from None
        except KilledWorker:
            raise ClusterLost(
                f"--cluster {self.address}: the workers running {self.jobs[unit[0]][1].label} died {RETRIES + 1} "
                "times (out of memory, or killed)"
            ) from None
        for i, (events, paused, seconds) in zip(unit, results, strict=False):
            for event in events:
                if isinstance(event, Done) and i in self.carried:
                    event = Done(_added(self.carried.pop(i), event.timing))
                self.handle(i, event)
            kind = self.took.setdefault(_kind(self.jobs[i]), [0, 0.0])
            kind[0], kind[1] = kind[0] + 1, kind[1] + seconds
            if paused is not None:
                config, task, _, pace = self.jobs[i]
                self.jobs[i] = (config, task, (paused.episodes, paused.state), pace)
                self.carried[i] = _added(self.carried.get(i, {}), paused.timing)
        again = unit[len(results) - 1 : len(results)] if results and results[-1][1] is not None else []
        self.queue.extendleft(reversed(again + unit[len(results) :]))  # at the front, in plan order


def _kind(job: Any) -> tuple[str, Any]:
    return job[1].method, job[1].maze


def _added(before: dict[str, float], after: dict[str, float]) -> dict[str, float]:
    """The timing of a task run in segments: compute added up, its first call the first segment's."""
    if not before:
        return dict(after)
    summed = {k: before.get(k, 0) + v for k, v in after.items() if not k.startswith("first_call")}
    return {**after, **summed, **{k: v for k, v in before.items() if k.startswith("first_call")}}


def _texts(jobs: list[Any]) -> dict[str, str]:
    """The text of every maze file the jobs run on, by path as the tasks name it."""
    from mwurl_cli.model.maze import maze_text

    paths = {str(job[1].maze) for job in jobs if isinstance(job[1].maze, Path)}
    return {p: maze_text(p) for p in sorted(paths)}


def _deadline(address: str) -> float:
    """How long reaching `address` may take: a LocalCluster starts its worker processes, a scheduler answers."""
    return LOCAL_SECONDS if address.startswith("local:") else CONNECT_SECONDS * 2


def waited(work: Callable[[], Any], seconds: float, address: str) -> Any:
    """work() run in a thread of its own while this one looks at the signals (a first Ctrl-C stops the wait at once)
    and the clock: past `seconds`, one MwurlError. Its exception, if it raised one, is raised here."""
    out: dict[str, Any] = {}

    def go() -> None:
        try:
            out["value"] = work()
        except BaseException as e:  # noqa: BLE001 - handed to the waiting thread
            out["error"] = e

    thread = threading.Thread(target=go, name="mwurl-cluster-wait", daemon=True)
    thread.start()
    moment("waiting for the cluster")
    until = time.monotonic() + seconds
    while thread.is_alive():
        signals.check()
        if time.monotonic() > until:
            raise MwurlError(f"--cluster {address}: no answer within {seconds:g} s; is the scheduler running there?")
        thread.join(0.1)
    if "error" in out:
        raise out["error"]
    return out["value"]


def connect(address: str) -> tuple[Any, Any]:
    """(client, LocalCluster or None) for an address; one MwurlError when there is no such cluster."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise MwurlError(
            f"--cluster {address}: needs dask.distributed, an optional extra: pip install 'mwurl[dask]'"
        ) from None
    # distributed logs a lost connection with its traceback; mwurl says it in one line (ClusterLost)
    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"] + ["distributed"]:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    _bounded_logs()
    local = None
    try:
        if address.startswith("local:"):
            n = address.removeprefix("local:")
            if not n.isdigit() or int(n) < 1:
                raise MwurlError(f"--cluster {address}: local:N needs a number of workers N >= 1")
            local = LocalCluster(
                n_workers=int(n),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.ERROR,
            )
            return Client(local), local
        if address.endswith(".json"):
            return Client(_scheduler_address(address), timeout=CONNECT_SECONDS), None
        return Client(address, timeout=CONNECT_SECONDS), None
    except MwurlError:
        raise
    except (OSError, TimeoutError, ValueError) as e:
        if local is not None:
            local.close()
        raise MwurlError(f"--cluster {address}: no scheduler answers there ({type(e).__name__}: {e})") from None
    except Exception as e:  # noqa: BLE001 - whatever a server that is not Dask's sends (read as a frame: MemoryError)
        if local is not None:
            local.close()
        raise MwurlError(
            f"--cluster {address}: something answers there, but not a Dask scheduler ({type(e).__name__})"
        ) from None


#: How many recent messages (and transitions) distributed keeps for debugging, per connection. Its default, 1,000,
#: keeps the last 1,000 batches sent to each worker and to the scheduler, each holding whole units (their tasks,
#: configs and maze texts): at 100,000 tiny tasks that was 4 KB a task in the process that runs the scheduler.
LOG_LENGTH = 16


def _bounded_logs() -> None:
    """Keep distributed's message logs short in this process: the client's, and a local:N cluster's scheduler's."""
    import dask

    dask.config.set({"distributed.admin.low-level-log-length": LOG_LENGTH})


def _scheduler_address(path: str) -> str:
    """The address in a scheduler file (as `dask scheduler --scheduler-file` writes it); a file that is not there or
    names no address is one MwurlError (Dask itself would wait for the file forever)."""
    try:
        info = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MwurlError(
            f"--cluster {path}: no such scheduler file; start the scheduler with dask scheduler --scheduler-file "
            f"{path} first"
        ) from None
    except (OSError, ValueError) as e:
        raise MwurlError(f"--cluster {path}: not a readable scheduler file ({e})") from None
    if not isinstance(info, dict) or not isinstance(info.get("address"), str):
        raise MwurlError(f"--cluster {path}: the scheduler file names no address")
    return info["address"]


def check_versions(client: Any, address: str) -> None:
    here = versions()
    for worker, theirs in client.run(_worker_versions).items():
        differ = [f"{k} {theirs.get(k)} there, {v} here" for k, v in here.items() if theirs.get(k) != v]
        if differ:
            raise MwurlError(
                f"--cluster {address}: worker {worker} runs other versions ({'; '.join(differ)}); its numbers could "
                "differ: install the same on every worker"
            )
    if not client.scheduler_info().get("workers"):
        raise MwurlError(f"--cluster {address}: the scheduler has no workers")
