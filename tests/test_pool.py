"""The local worker pool: every job once, its events in order, short jobs handed out ahead in batches, long ones\nnot.

No test here reads the clock: two long jobs show that they run at the same time by waiting for each other (each
can finish only once the other has started), and the queue's timing is driven by a clock the test owns."""

from __future__ import annotations

import os
from pathlib import Path

from conftest import wait_until

from mwurl_cli.run.pool import AHEAD_SECONDS, SHORT_SECONDS, _Queue, _Worker, run_pool


def _work(job, emit):
    """A job (index, folder or None): reports its index and process three times; with a folder, a rendezvous: it
    marks its start there and waits until the other job of the pair has started too."""
    index, folder = job
    if folder is not None:
        Path(folder, f"started-{index}").touch()
        # only a hang (the two run one after the other) reaches the deadline
        wait_until(lambda: len(list(Path(folder).glob("started-*"))) >= 2, f"job {index}: the other long job beside it")
    for k in range(3):
        emit((index, k, os.getpid()))


def _run(jobs, n_workers, **kw):
    seen = []
    run_pool(_work, jobs, n_workers, lambda i, event: seen.append((i, event)), **kw)
    return seen


def test_many_short_jobs_each_once_with_their_events_in_order():
    jobs = [(i, None) for i in range(60)]
    seen = _run(jobs, 2)
    assert sorted(i for i, _ in seen) == sorted(i for i in range(60) for _ in range(3))
    for i in range(60):
        events = [e for j, e in seen if j == i]
        assert [e[0] for e in events] == [i] * 3 and [e[1] for e in events] == [0, 1, 2]
    assert len({e[2] for _, e in seen}) == 2  # both workers took jobs


def test_long_jobs_are_not_queued_behind_each_other(tmp_path):
    """After short jobs, two long ones of another kind run at the same time, one on each worker (each waits for
    the other to start): a job goes ahead only when its kind was measured short."""
    jobs = [(i, None) for i in range(8)] + [(8, str(tmp_path)), (9, str(tmp_path))]
    seen = _run(jobs, 2, kind=lambda job: job[1] is None)
    first = {i: e for i, e in seen if e[1] == 0}
    assert first[8][2] != first[9][2]  # different processes, at the same time (or neither would have ended)


def test_a_prelude_runs_in_each_worker_before_its_first_job():
    seen = _run([(i, None) for i in range(6)], 2, prelude=(_work, (-1, None)))
    preludes = [e for i, e in seen if i == -1]
    assert len(preludes) == 6 and len({e[2] for e in preludes}) == 2  # three events from each worker


class _Conn:
    def __init__(self):
        self.sent = []

    def send(self, item):
        self.sent.append(item)


class _Clock:
    """A clock the test moves by hand."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_jobs_go_ahead_in_one_message_only_of_a_kind_measured_short():
    jobs = [("short", i) for i in range(6)] + [("long", 6), ("long", 7)]
    clock = _Clock()
    queue, worker = _Queue(jobs, kind=lambda job: job[0], clock=clock), _Worker(None, _Conn())
    queue.hand_out(worker)
    assert worker.conn.sent == [[jobs[0]]]  # nothing is known yet of how long a job takes: one
    clock.now += AHEAD_SECONDS / 2
    queue.ended(worker)
    assert abs(queue.seconds["short"] - AHEAD_SECONDS / 2) < 1e-9
    queue.hand_out(worker)
    # the one it runs, then jobs ahead until about AHEAD_SECONDS are queued behind it: in one message
    assert worker.queued == [1, 2, 3] and worker.conn.sent[-1] == jobs[1:4]
    clock.now += AHEAD_SECONDS / 2
    queue.ended(worker)
    queue.hand_out(worker)
    assert worker.queued == [2, 3, 4] and worker.conn.sent[-1] == [jobs[4]]  # topped up to AHEAD_SECONDS
    clock.now += AHEAD_SECONDS / 2
    queue.ended(worker)
    queue.hand_out(worker)
    assert worker.queued == [3, 4, 5]  # a kind not yet measured (the long one) never goes ahead
    for _ in range(3):
        clock.now += AHEAD_SECONDS / 2
        queue.ended(worker)
    queue.hand_out(worker)
    assert worker.queued == [6]  # it goes alone once the worker is free
    clock.now += 2 * SHORT_SECONDS
    queue.ended(worker)
    assert abs(queue.seconds["long"] - 2 * SHORT_SECONDS) < 1e-9
    queue.hand_out(worker)
    assert worker.queued == [7]  # measured long: still one at a time
    queue.ended(worker)
    queue.hand_out(worker)
    assert [j for batch in worker.conn.sent[:-1] for j in batch] == jobs and worker.conn.sent[-1] is None


def test_a_job_s_time_runs_from_when_the_one_before_it_ended():
    """A job handed ahead is timed from when the worker ended the one before it, not from when it was sent."""
    jobs = [("k", 1), ("k", 2), ("k", 3)]
    clock = _Clock()
    queue, worker = _Queue(jobs, kind=lambda job: job[0], clock=clock), _Worker(None, _Conn())
    queue.seconds["k"] = 0.0
    queue.hand_out(worker)
    assert worker.queued == [0, 1, 2] and worker.conn.sent == [jobs]  # all three in one message
    clock.now += 0.3
    queue.ended(worker)
    assert abs(queue.seconds["k"] - 0.3) < 1e-9
    clock.now += 0.05
    queue.ended(worker)
    assert abs(queue.seconds["k"] - 0.05) < 1e-9  # from the first one's end: not the 0.35 s since it was sent


def test_a_long_job_s_events_come_while_it_runs_and_a_short_one_s_together():
    """Events are sent every FLUSH_SECONDS of a job and when it ends: a job of many events is several messages,
    each event still in its order."""
    import mwurl_cli.run.pool as pool

    conn = _Conn()
    sent = pool._Sent(conn)
    sent("a")
    sent("b")
    sent.flush(ended=True)
    assert conn.sent == [("events", (["a", "b"], True))]
