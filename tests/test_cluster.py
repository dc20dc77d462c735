"""Runs on a Dask cluster (loopback): rows byte-identical to --jobs 1, and the faults a cluster has."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import ROOT, mwurl_command, write
from test_cli import assert_user_error, mwurl

from mwurl_cli import cluster

CSVS = ("episodes.csv", "evals.csv", "policies.csv", "experts.csv", "feedback.csv", "diagnostics.csv", "points.csv")
EVERY = """\
name: every
mazes: [{root}/mazes/tiny.txt, {root}/mazes/open5.txt]
rewards: {{step: -1, goal: 0, hole: -10}}
episodes: {episodes}
max_steps: 40
seeds: 2
eval_every: 20
methods:
  q-learning: {{alpha: 0.5}}
  sarsa: {{alpha: 0.5}}
  expected-sarsa: {{alpha: 0.5}}
  actor-critic: {{}}
  policy-experts: {{update: exp, signal: q-star}}
  grid-experts: {{}}
  reward-experts: {{feedback_every: 20}}
"""
SWEEP = EVERY + "sweep:\n  params: {{methods.q-learning.alpha: [0.2, 0.8]}}\n  select: {{metric: auc, test_seeds: 2}}\n"


def after_first_task(run: subprocess.Popen) -> list[str]:
    """Read the run's progress lines until its first task is done (a running cluster, more tasks to come)."""
    seen = []
    for line in run.stderr:
        seen.append(line)
        if " done" in line:
            return seen
    raise AssertionError("".join(seen))


def files(folder: Path) -> dict[str, bytes]:
    return {n: (folder / n).read_bytes() for n in CSVS if (folder / n).is_file()}


def only(out: Path) -> Path:
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    return folder


def here(config: Path, out: Path) -> Path:
    assert mwurl("run", config, "--out", out, "--jobs", "1").exit_code == 0
    return only(out)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """`dask scheduler` and two `dask worker` processes on loopback, by a scheduler file."""
    base = tmp_path_factory.mktemp("dask")
    file = base / "scheduler.json"
    common = {"cwd": base, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    sched = subprocess.Popen(
        ["dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
        **common,
    )
    workers = [
        subprocess.Popen(
            ["dask", "worker", "--scheduler-file", str(file), "--nthreads", "1", "--no-nanny", "--no-dashboard"],
            **common,
        )
        for _ in range(2)
    ]
    from distributed import Client

    deadline = time.time() + 60
    while not file.is_file() and time.time() < deadline:
        time.sleep(0.2)
    with Client(scheduler_file=str(file), timeout=30) as client:
        client.wait_for_workers(2, timeout=60)
    yield file, sched, workers
    for p in [*workers, sched]:
        p.kill()
        p.wait()


@pytest.mark.slow
@pytest.mark.parametrize("text", [EVERY, SWEEP], ids=["every-method", "sweep"])
def test_a_local_cluster_writes_the_rows_of_jobs_1(tmp_path, text):
    config = write(tmp_path / "c.yaml", text.format(root=ROOT, episodes=60))
    ran = mwurl("run", config, "--out", tmp_path / "dask", "--cluster", "local:2")
    assert ran.exit_code == 0, ran.output
    assert files(only(tmp_path / "dask")) == files(here(config, tmp_path / "here"))


@pytest.mark.slow
@pytest.mark.parametrize("text", [EVERY, SWEEP], ids=["every-method", "sweep"])
def test_a_scheduler_and_two_workers_write_the_rows_of_jobs_1(tmp_path, scheduler, text):
    file, _, _ = scheduler
    config = write(tmp_path / "c.yaml", text.format(root=ROOT, episodes=60))
    ran = mwurl("run", config, "--out", tmp_path / "dask", "--cluster", file)
    assert ran.exit_code == 0, ran.output
    assert files(only(tmp_path / "dask")) == files(here(config, tmp_path / "here"))


def test_no_scheduler_at_the_address_is_one_line():
    started = time.time()
    result = mwurl("run", ROOT / "configs" / "quickstart.yaml", "--cluster", "tcp://127.0.0.1:9")
    assert_user_error(result, "--cluster tcp://127.0.0.1:9: no scheduler answers there")
    assert time.time() - started < cluster.CONNECT_SECONDS + 20


def test_workers_of_other_versions_are_refused(tmp_path, monkeypatch):
    real = cluster.versions
    monkeypatch.setattr(cluster, "versions", lambda: {**real(), "numba": "0.0.1"})  # this process's, not theirs
    config = write(tmp_path / "c.yaml", EVERY.format(root=ROOT, episodes=20))
    assert_user_error(mwurl("run", config, "--out", tmp_path, "--cluster", "local:1"), "runs other versions", "numba")


@pytest.mark.slow
def test_a_worker_killed_mid_run_changes_no_row(tmp_path, scheduler):
    file, _, workers = scheduler
    config = write(tmp_path / "c.yaml", EVERY.format(root=ROOT, episodes=1500))
    run = subprocess.Popen(
        [*mwurl_command(), "run", str(config), "--out", str(tmp_path / "dask"), "--cluster", str(file)]
    )
    time.sleep(4)
    workers[0].send_signal(signal.SIGKILL)  # its tasks run again on the other worker
    assert run.wait(timeout=300) == 0
    assert files(only(tmp_path / "dask")) == files(here(config, tmp_path / "here"))


@pytest.mark.slow
def test_an_interrupted_client_resumes_on_the_cluster_and_a_lost_scheduler_is_one_line(tmp_path):
    config = write(tmp_path / "c.yaml", EVERY.format(root=ROOT, episodes=1500))
    reference = here(config, tmp_path / "here")
    cmd = [*mwurl_command(), "run", str(config), "--out", str(tmp_path / "dask"), "--cluster", "local:2"]
    run = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True)
    seen = after_first_task(run)
    os.kill(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=120)
    err = "".join(seen) + err
    folder = only(tmp_path / "dask")
    assert "resume with: mwurl resume" in err, err
    assert json.loads((folder / "manifest.json").read_text())["status"] == "interrupted"
    resumed = mwurl("resume", folder, "--cluster", "local:2")
    assert resumed.exit_code == 0, resumed.output
    assert files(folder) == files(reference)
    # the scheduler lost mid-run: the run stops, kept and resumable, with one line
    base = tmp_path / "lost"
    base.mkdir()
    file = base / "s.json"
    sched = subprocess.Popen(
        ["dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
        cwd=base,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = subprocess.Popen(
        ["dask", "worker", "--scheduler-file", str(file), "--nthreads", "1", "--no-nanny", "--no-dashboard"],
        cwd=base,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        while not file.is_file():
            time.sleep(0.2)
        run = subprocess.Popen(
            [*mwurl_command(), "run", str(config), "--out", str(base / "out"), "--cluster", str(file)],
            stderr=subprocess.PIPE,
            text=True,
        )
        after_first_task(run)
        sched.kill()
        _, err = run.communicate(timeout=120)
    finally:
        for p in (worker, sched):
            p.kill()
            p.wait()
    assert run.returncode == 2, err
    lines = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and "the cluster was lost" in lines[0] and "resume with" in lines[0], err
    assert "Traceback" not in err
    lost = only(base / "out")
    assert mwurl("resume", lost).exit_code == 0
    assert files(lost) == files(reference)


def test_the_worker_side_of_a_task_is_the_local_one():
    """What a worker runs is run_task itself: the events a local run emits, in order."""
    from mwurl_cli.config import load_config
    from mwurl_cli.plan import plan_tasks

    config = load_config(ROOT / "configs" / "quickstart.yaml", options={"episodes": (20, "--episodes")})
    task = plan_tasks(config)[0]
    events = cluster._remote((config, task, None))
    assert type(events[-1]).__name__ == "Done" and sum(e.count for e in events if hasattr(e, "count")) > 20
