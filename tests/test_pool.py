"""The local worker pool: every job once, its events in order, short jobs handed out one ahead, long ones not."""

from __future__ import annotations

import os
import time

from mwurl_cli.run.pool import SHORT_SECONDS, _Queue, _Worker, run_pool


def _work(job, emit):
    """A job (index, seconds): sleeps, then reports its index, its process and when it began and ended."""
    index, seconds = job
    began = time.monotonic()
    time.sleep(seconds)
    for k in range(3):
        emit((index, k, os.getpid(), began, time.monotonic()))


def _run(jobs, n_workers):
    seen = []
    run_pool(_work, jobs, n_workers, lambda i, event: seen.append((i, event)))
    return seen


def test_many_short_jobs_each_once_with_their_events_in_order():
    jobs = [(i, 0.0) for i in range(60)]
    seen = _run(jobs, 2)
    assert sorted(i for i, _ in seen) == sorted(i for i in range(60) for _ in range(3))
    for i in range(60):
        events = [e for j, e in seen if j == i]
        assert [e[0] for e in events] == [i] * 3 and [e[1] for e in events] == [0, 1, 2]
    assert len({e[2] for _, e in seen}) == 2  # both workers took jobs


def test_long_jobs_are_not_queued_behind_each_other():
    """After short jobs, two long ones of another kind run at the same time, one on each worker: a job goes ahead
    only when its kind was measured short (the first job of each worker is measured with its start-up)."""
    jobs = [(i, 0.0) for i in range(8)] + [(8, 2.0), (9, 2.0)]  # 2 s: margin for a worker slow to start
    seen = []
    run_pool(_work, jobs, 2, lambda i, event: seen.append((i, event)), kind=lambda job: job[1])
    first = {i: e for i, e in seen if e[1] == 0}
    assert first[8][2] != first[9][2]  # different processes
    assert first[9][3] < first[8][4] and first[8][3] < first[9][4]  # their times overlap


class _Conn:
    def __init__(self):
        self.sent = []

    def send(self, item):
        self.sent.append(item)


def test_one_ahead_only_of_a_kind_measured_short():
    jobs = [("short", 1), ("short", 2), ("short", 3), ("long", 4), ("long", 5)]
    queue, worker = _Queue(jobs, kind=lambda job: job[0]), _Worker(None, _Conn())
    queue.hand_out(worker)
    assert worker.conn.sent == [jobs[0]]  # nothing is known yet of how long a job takes: one
    queue.ended(worker)
    queue.seconds["short"] = SHORT_SECONDS / 2  # as if it had taken half the threshold
    queue.hand_out(worker)
    assert worker.queued == [1, 2]  # a short kind: one ahead
    queue.ended(worker)
    queue.seconds["short"] = SHORT_SECONDS / 2
    queue.hand_out(worker)
    assert worker.queued == [2]  # a kind not yet measured (the long one) never goes ahead
    queue.ended(worker)
    queue.hand_out(worker)
    assert worker.queued == [3]  # it goes alone once the worker is free
    time.sleep(0.01)
    queue.ended(worker)
    queue.seconds["long"] = 2 * SHORT_SECONDS
    queue.hand_out(worker)
    assert worker.queued == [4]  # measured long: still one at a time
    queue.ended(worker)
    queue.hand_out(worker)
    assert worker.conn.sent == [*jobs, None] and worker.queued == []  # all out: the worker is told to end


def test_a_job_s_time_runs_from_when_the_one_before_it_ended():
    """A job handed ahead is timed from when the worker ended the one before it, not from when it was sent."""
    jobs = [("k", 1), ("k", 2), ("k", 3)]
    queue, worker = _Queue(jobs, kind=lambda job: job[0]), _Worker(None, _Conn())
    queue.seconds["k"] = 0.0
    queue.hand_out(worker)
    assert worker.queued == [0, 1]  # the second sent with the first
    time.sleep(0.3)
    queue.ended(worker)
    assert 0.3 <= queue.seconds["k"] < 1
    time.sleep(0.05)
    queue.ended(worker)
    assert 0.05 <= queue.seconds["k"] < 0.3  # from the first one's end: not the 0.35 s since it was sent
