"""Local worker processes for the runner: jobs handed out in batches, events back over one pipe per worker.

The main process keeps every decision: it hands out jobs (several at once of a kind measured short, see
SHORT_SECONDS), receives each worker's events and writes them, and ends the workers when it stops. A worker sends
a job's events together when the job ends, or every FLUSH_SECONDS while it runs (so a long job's rows and
checkpoints reach the folder as it goes): a study of tiny jobs costs a message per batch and one back per job, not
one per event. Workers ignore SIGINT and SIGTERM (a Ctrl-C reaches the whole process group; the main process
decides what it means) and die with the main process however it ends, SIGKILL included (Linux's parent-death
signal, and a check of the parent's pid between tasks elsewhere). A pipe per worker, rather than a shared queue,
means that a worker killed mid-write can corrupt nothing the others use.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable, Hashable
from multiprocessing.connection import Connection, wait
from typing import Any

from mwurl_cli import signals
from mwurl_cli.errors import MwurlError

#: work(job, emit) runs one job in a worker; emit(event) sends an event (any picklable object) to the main process.
Work = Callable[[Any, Callable[[Any], None]], None]

#: A job whose kind (see run_pool) last took less than this many seconds is handed to a worker before it ends the
#: job it has, so it never waits for the main process between short jobs (a sweep's thousand tasks of a few
#: milliseconds): as many as make about AHEAD_SECONDS of work (at most MAX_AHEAD), sent in one message. Only of a
#: kind measured short, so a long job never waits behind another while a worker is idle; and the jobs a worker
#: holds at the end are at most AHEAD_SECONDS of work that the other worker could have done.
SHORT_SECONDS, AHEAD_SECONDS, MAX_AHEAD = 0.2, 0.05, 256
#: A running job's events are sent at least this often (and all of them when it ends).
FLUSH_SECONDS = 0.1


def run_pool(
    work: Work,
    jobs: list[Any],
    n_workers: int,
    handle: Callable[[int, Any], None],
    kind: Callable[[Any], Hashable] = lambda job: None,
    prelude: tuple[Work, Any] | None = None,
    start: str = "spawn",
) -> None:
    """Run `work(jobs[i], emit)` for every i in `n_workers` processes; `handle(i, event)` gets each event in the
    main process, in the order the job emitted them. Jobs of the same `kind(job)` are expected to take about as
    long as each other. `prelude` = (fn, arg): each worker runs fn(arg, emit) before its first job, and its events
    come to `handle(-1, event)`. Stops between events on a signal. `start` is multiprocessing's start method: spawn
    (a fresh interpreter: nothing of the main process's threads or state), or forkserver (forked from a server that
    has loaded what the workers need, see `warm`)."""
    ctx = multiprocessing.get_context(start)
    workers: dict[Connection, _Worker] = {}
    queue = _Queue(jobs, kind)

    def kill_all(signum: int) -> None:
        for worker in workers.values():
            worker.process.kill()

    try:
        for _ in range(min(n_workers, len(jobs))):
            here, there = ctx.Pipe()
            # a forkserver worker's parent is the server, which ends when this process does
            parent = os.getpid() if start == "spawn" else None
            process = ctx.Process(target=_serve, args=(there, work, parent, prelude), daemon=True)
            process.start()
            there.close()
            workers[here] = _Worker(process, here)
            queue.hand_out(workers[here])
        with signals.on_urgent(kill_all):
            _serve_events(workers, queue, handle)
    finally:
        _stop(workers)


def warm(modules: list[str]) -> str:
    """Start, in the background, the server that forkserver workers are forked from, with `modules` loaded, so that
    a pool started later begins at once; returns the start method to give run_pool (spawn where there is no
    forkserver)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    from multiprocessing import forkserver

    multiprocessing.get_context("forkserver").set_forkserver_preload(modules)
    forkserver.ensure_running()
    return "forkserver"


def _serve_events(workers: dict, queue: _Queue, handle: Callable[[int, Any], None]) -> None:
    """Pass each worker's events on until every job is done; a worker that ended early is an error."""
    while any(w.queued for w in workers.values()):
        signals.check()
        for conn in wait([c for c, w in workers.items() if w.queued], timeout=0.1):
            worker = workers[conn]
            process = worker.process
            try:
                kind, payload = conn.recv()
            except (EOFError, OSError):
                process.join(1)
                raise MwurlError(
                    f"worker process {process.pid} ended unexpectedly (exit code {process.exitcode}) "
                    "while running a task"
                ) from None
            if kind == "error":
                raise MwurlError(payload)
            if kind == "crash":
                raise RuntimeError(f"a worker process failed:\n{payload}")
            if kind == "ready":
                worker.since = time.monotonic()  # its first job begins after its warm-up
                handle(-1, payload)
                continue
            events, ended = payload
            for event in events:
                handle(worker.queued[0], event)
            if ended:
                queue.ended(worker)
                queue.hand_out(worker)


class _Worker:
    """A worker process, its pipe, the jobs handed to it (it runs the first) and when that one began."""

    def __init__(self, process: Any, conn: Any):
        self.process, self.conn, self.queued, self.since = process, conn, [], time.monotonic()


class _Queue:
    """The jobs not yet handed out, in order, and how long each kind of job last took (by `clock`)."""

    def __init__(self, jobs: list[Any], kind: Callable[[Any], Hashable], clock: Callable[[], float] = time.monotonic):
        self.jobs, self.kind, self.next, self.seconds, self.clock = jobs, kind, 0, {}, clock

    def ended(self, worker: _Worker) -> None:
        """The worker's first job ended: record its time; the one queued behind it (if any) begins now."""
        now = self.clock()
        self.seconds[self.kind(self.jobs[worker.queued.pop(0)])] = now - worker.since
        worker.since = now

    def hand_out(self, worker: _Worker) -> None:
        """Keep the worker busy: a job when it has none, and jobs ahead of a kind measured short, up to about
        AHEAD_SECONDS of them queued, sent in one message; None (the end) when it has none and none are left."""
        batch: list[Any] = []
        # queued behind the one it runs (jobs handed ahead are of one kind: the last one's time for each)
        ahead = (len(worker.queued) - 1) * self._seconds(worker.queued[-1]) if worker.queued else 0.0
        while self.next < len(self.jobs) and len(batch) < MAX_AHEAD:
            if worker.queued and not (self._seconds(self.next) < SHORT_SECONDS and ahead < AHEAD_SECONDS):
                break
            if not worker.queued:
                worker.since = self.clock()
            else:
                ahead += self._seconds(self.next)
            worker.queued.append(self.next)
            batch.append(self.jobs[self.next])
            self.next += 1
        if batch:
            worker.conn.send(batch)
        elif not worker.queued:
            worker.conn.send(None)

    def _seconds(self, i: int) -> float:
        """What a job of this kind last took (SHORT_SECONDS while none has ended: not short)."""
        return self.seconds.get(self.kind(self.jobs[i]), SHORT_SECONDS)


def _stop(workers: dict) -> None:
    """End every worker now: a finished one has already left its loop; one still computing is killed."""
    for worker in workers.values():
        if worker.process.is_alive() and worker.queued:
            worker.process.kill()
        worker.conn.close()
    for process in (w.process for w in workers.values()):
        process.join(2)
        if process.is_alive():  # pragma: no cover - a worker that did not take its last message
            process.kill()
            process.join(2)


def _serve(conn: Connection, work: Work, parent: int | None, prelude: tuple[Work, Any] | None = None) -> None:
    """A worker's loop: its prelude, then take a job, run it, send its events; None or a closed pipe ends it. It
    ends with `parent` (None: the process that forked it)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    parent = os.getppid() if parent is None else parent
    _die_with_parent(parent)
    if prelude is not None and not _guarded(conn, lambda: prelude[0](prelude[1], lambda e: conn.send(("ready", e)))):
        return
    while True:
        try:
            batch = conn.recv()
        except (EOFError, OSError):
            return
        if batch is None or os.getppid() != parent:
            return
        for job in batch:

            def step(job: Any = job) -> None:
                sent = _Sent(conn)
                work(job, sent)
                sent.flush(ended=True)

            if not _guarded(conn, step):
                return


class _Sent:
    """A running job's events, sent to the main process together: when it ends, and every FLUSH_SECONDS."""

    def __init__(self, conn: Connection):
        self.conn, self.events, self.since = conn, [], time.monotonic()

    def __call__(self, event: Any) -> None:
        self.events.append(event)
        if time.monotonic() - self.since >= FLUSH_SECONDS:
            self.flush()

    def flush(self, ended: bool = False) -> None:
        self.conn.send(("events", (self.events, ended)))
        self.events, self.since = [], time.monotonic()


def _guarded(conn: Connection, step: Callable[[], None]) -> bool:
    """Run a worker's step; False after an error it reported to the main process (the worker then ends)."""
    try:
        try:
            step()
            return True
        except MwurlError as e:
            conn.send(("error", str(e)))
            return False
        except (BrokenPipeError, ConnectionResetError):
            raise
        except BaseException:  # noqa: BLE001 - a bug: its traceback goes to the main process
            conn.send(("crash", traceback.format_exc()))
            return False
    except OSError:  # the main process is gone (its death signal is on the way): end quietly
        os._exit(1)


def _die_with_parent(parent: int) -> None:
    """Ask the kernel to SIGKILL this process when its parent ends (Linux), and end now if it already has."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass
    if os.getppid() != parent:
        os._exit(1)
