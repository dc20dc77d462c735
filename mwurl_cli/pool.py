"""Local worker processes for the runner: one task at a time each, events back over one pipe per worker.

The main process keeps every decision: it hands out tasks, receives each worker's events and writes them, and
ends the workers when it stops. Workers ignore SIGINT and SIGTERM (a Ctrl-C reaches the whole process group; the
main process decides what it means) and die with the main process however it ends, SIGKILL included
(Linux's parent-death signal, and a check of the parent's pid between tasks elsewhere). A pipe per worker, rather
than a shared queue, means that a worker killed mid-write can corrupt nothing the others use.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection, wait
from typing import Any

from mwurl_cli import signals
from mwurl_cli.errors import MwurlError

#: work(job, emit) runs one job in a worker; emit(event) sends an event (any picklable object) to the main process.
Work = Callable[[Any, Callable[[Any], None]], None]


def run_pool(work: Work, jobs: list[Any], n_workers: int, handle: Callable[[int, Any], None]) -> None:
    """Run `work(jobs[i], emit)` for every i in `n_workers` processes; `handle(i, event)` gets each event in the
    main process, in the order the job emitted them. Stops between events on a signal."""
    ctx = multiprocessing.get_context("spawn")
    workers: dict[Connection, tuple[Any, int | None]] = {}
    upcoming = iter(range(len(jobs)))

    def kill_all(signum: int) -> None:
        for process, _ in workers.values():
            process.kill()

    try:
        for _ in range(min(n_workers, len(jobs))):
            here, there = ctx.Pipe()
            process = ctx.Process(target=_serve, args=(there, work, os.getpid()), daemon=True)
            process.start()
            there.close()
            workers[here] = (process, None)
            _hand_out(here, workers, upcoming, jobs)
        with signals.on_urgent(kill_all):
            _serve_events(workers, upcoming, jobs, handle)
    finally:
        _stop(workers)


def _serve_events(workers: dict, upcoming: Any, jobs: list[Any], handle: Callable[[int, Any], None]) -> None:
    """Pass each worker's events on until every job is done; a worker that ended early is an error."""
    while any(index is not None for _, index in workers.values()):
        signals.check()
        for conn in wait([c for c, (_, i) in workers.items() if i is not None], timeout=0.1):
            process, index = workers[conn]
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
            if kind == "end":
                _hand_out(conn, workers, upcoming, jobs)
            else:
                handle(index, payload)


def _hand_out(conn: Connection, workers: dict, upcoming: Any, jobs: list[Any]) -> None:
    process, _ = workers[conn]
    index = next(upcoming, None)
    workers[conn] = (process, index)
    conn.send(None if index is None else jobs[index])


def _stop(workers: dict) -> None:
    """End every worker now: a finished one has already left its loop; one still computing is killed."""
    for conn, (process, index) in workers.items():
        if process.is_alive() and index is not None:
            process.kill()
        conn.close()
    for process, _ in workers.values():
        process.join(2)
        if process.is_alive():  # pragma: no cover - a worker that did not take its last message
            process.kill()
            process.join(2)


def _serve(conn: Connection, work: Work, parent: int) -> None:
    """A worker's loop: take a job, run it, send its events; None or a closed pipe ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _die_with_parent(parent)
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None or os.getppid() != parent:
            return
        try:
            try:
                work(job, lambda event: conn.send(("event", event)))
                conn.send(("end", None))
            except MwurlError as e:
                conn.send(("error", str(e)))
                return
            except (BrokenPipeError, ConnectionResetError):
                raise
            except BaseException:  # noqa: BLE001 - a bug: its traceback goes to the main process
                conn.send(("crash", traceback.format_exc()))
                return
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
