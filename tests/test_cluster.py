"""Runs on a Dask cluster (loopback): rows byte-identical to --jobs 1, and the faults a cluster has."""

from __future__ import annotations

import dataclasses
import json
import signal
import subprocess
from pathlib import Path

import pytest
from commands import cli, names, refused
from conftest import PATIENCE, ROOT, needs, wait_until, write

from mwurl_cli.config.load import load_config
from mwurl_cli.config.plan import make_plan
from mwurl_cli.folder.checkpoints import read_checkpoint
from mwurl_cli.run import cluster
from mwurl_cli.run.task_loop import Checkpoint, Done, Pace, Rows, run_task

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


def files(folder: Path) -> dict[str, bytes]:
    return {n: (folder / n).read_bytes() for n in CSVS if (folder / n).is_file()}


def only(out: Path) -> Path:
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    return folder


def here(config: Path, out: Path) -> Path:
    assert cli("run", config, "--out", out, "--jobs", "1").exit_code == 0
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

    wait_until(file.is_file, "dask scheduler writes its scheduler file")
    with Client(scheduler_file=str(file), timeout=PATIENCE) as client:
        client.wait_for_workers(2, timeout=PATIENCE)
    yield file, sched, workers
    for p in [*workers, sched]:
        p.kill()
        p.wait()


@pytest.mark.slow
@pytest.mark.parametrize("text", [EVERY, SWEEP], ids=["every-method", "sweep"])
def test_a_local_cluster_writes_the_rows_of_jobs_1(tmp_path, text, monkeypatch):
    """... and a sweep's test stage runs on the cluster its tuning ran on: one connection, one LocalCluster."""
    connected = []
    real = cluster.connect
    monkeypatch.setattr(cluster, "connect", lambda address: connected.append(address) or real(address))
    config = write(tmp_path / "c.yaml", text.format(root=ROOT, episodes=60))
    ran = cli("run", config, "--out", tmp_path / "dask", "--cluster", "local:2")
    assert ran.exit_code == 0, ran.output
    assert connected == ["local:2"]
    assert files(only(tmp_path / "dask")) == files(here(config, tmp_path / "here"))


@pytest.mark.slow
@pytest.mark.parametrize("text", [EVERY, SWEEP], ids=["every-method", "sweep"])
def test_a_scheduler_and_two_workers_write_the_rows_of_jobs_1(tmp_path, scheduler, text):
    file, _, _ = scheduler
    config = write(tmp_path / "c.yaml", text.format(root=ROOT, episodes=60))
    ran = cli("run", config, "--out", tmp_path / "dask", "--cluster", file)
    assert ran.exit_code == 0, ran.output
    assert files(only(tmp_path / "dask")) == files(here(config, tmp_path / "here"))


@pytest.mark.slow
def test_no_scheduler_at_the_address_is_one_line(tmp_path):
    result = cli("run", ROOT / "configs" / "quickstart.yaml", "--cluster", "tcp://127.0.0.1:9", "--out", tmp_path)
    assert names(refused(result), "--cluster tcp://127.0.0.1:9: no scheduler answers there")


@pytest.mark.slow
def test_workers_of_other_versions_are_refused(tmp_path, monkeypatch):
    real = cluster.versions
    monkeypatch.setattr(cluster, "versions", lambda: {**real(), "numba": "0.0.1"})  # this process's, not theirs
    config = write(tmp_path / "c.yaml", EVERY.format(root=ROOT, episodes=20))
    assert names(refused(cli("run", config, "--out", tmp_path, "--cluster", "local:1")), "runs other versions", "numba")


@pytest.mark.slow
def test_a_worker_killed_mid_run_changes_no_row(tmp_path, scheduler, spawn):
    file, _, workers = scheduler
    config = write(tmp_path / "c.yaml", EVERY.format(root=ROOT, episodes=1500))  # tasks left at the kill
    process = spawn("run", config, "--out", tmp_path / "dask", "--cluster", file)
    process.wait_for("moment: task done")  # the cluster runs tasks
    workers[0].send_signal(signal.SIGKILL)  # its tasks run again on the other worker
    before = sum(line == "moment: task done" for line in list(process.lines))
    code, _, err = process.finish()
    assert code == 0, err
    done = sum(line == "moment: task done" for line in process.lines)
    assert before < done == len(make_plan(load_config(config)).tasks)  # tasks were still to come at the kill
    assert files(only(tmp_path / "dask")) == files(here(config, tmp_path / "here"))


@pytest.mark.slow
def test_an_interrupted_client_resumes_on_the_cluster_and_a_lost_scheduler_is_one_line(tmp_path, spawn):
    config = write(tmp_path / "c.yaml", EVERY.format(root=ROOT, episodes=500))
    reference = here(config, tmp_path / "here")
    held = {"MWURL_TEST_HOLD": "task done"}  # the writer holds at its first task until the signal: more to come
    process = spawn("run", config, "--out", tmp_path / "dask", "--cluster", "local:2", env=held)
    process.wait_for("moment: task done")
    process.signal(signal.SIGINT)
    code, _, err = process.finish()
    folder = only(tmp_path / "dask")
    assert "resume with: mwurl resume" in err, err
    assert json.loads((folder / "manifest.json").read_text())["status"] == "interrupted"
    resumed = cli("resume", folder, "--cluster", "local:2")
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
        wait_until(file.is_file, "dask scheduler writes its scheduler file")
        longer = write(tmp_path / "longer.yaml", EVERY.format(root=ROOT, episodes=3000))  # still running at the kill
        run = spawn("run", longer, "--out", base / "out", "--cluster", file)
        run.wait_for("moment: task done")
        sched.kill()
        code, _, err = run.finish()
    finally:
        for p in (worker, sched):
            p.kill()
            p.wait()
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1 and "the cluster was lost" in lines[0] and "resume with" in lines[0], err
    assert "Traceback" not in err
    lost = only(base / "out")
    assert cli("resume", lost).exit_code == 0
    assert files(lost) == files(here(longer, tmp_path / "here-longer"))


def quickstart(episodes: int):
    from mwurl_cli.config.load import load_config

    return load_config(ROOT / "configs" / "quickstart.yaml", options={"episodes": (episodes, "--episodes")})


def text_of(events: list, name: str) -> str:
    return "".join(e.text for e in events if isinstance(e, Rows) and e.file == name)


def here_events(config, task, pace=Pace()) -> list:
    events: list = []
    run_task(config, task, events.append, pace=pace)
    return events


def test_a_unit_on_a_worker_runs_its_tasks_from_the_maze_text_it_carries(tmp_path):
    """What a worker runs is run_task itself, on the maze text sent with the unit: the events of a local run, with
    the maze file nowhere on the worker's disk."""
    config = quickstart(20)
    tasks = make_plan(config).tasks[:3]
    elsewhere = {t: dataclasses.replace(t, maze=tmp_path / "not-here" / t.maze.name) for t in tasks}
    texts = {str(elsewhere[t].maze): t.maze.read_text() for t in tasks}
    results = cluster._remote(([(config, elsewhere[t], None, Pace()) for t in tasks], texts, 60.0))
    assert [paused for _, paused, _ in results] == [None] * 3
    for task, (events, _, _) in zip(tasks, results, strict=True):
        local = here_events(config, task)
        assert isinstance(events[-1], Done) and not any(isinstance(e, Checkpoint) for e in events)
        for name in ("episodes.csv", "evals.csv", "policies.csv", "experts.csv"):
            assert text_of(events, name) == text_of(local, name)
    assert not (tmp_path / "not-here").exists()


def test_a_task_paused_at_each_checkpoint_goes_on_to_the_rows_of_one_run(monkeypatch):
    """Segments (a checkpoint after every chunk here, Pace(checkpoint_seconds=0); the default period is in
    test_a_long_task_sends_its_rows_and_checkpoints_while_it_runs): each unit stops at its first checkpoint and
    the next goes on from it; the rows add up to those of one run, the steps of the segments to its steps."""
    config = quickstart(300)
    task = make_plan(config).tasks[0]
    whole = here_events(config, task, Pace(checkpoint_seconds=0.0))
    start, got, segments, timing = None, [], 0, {}
    while True:
        ((events, paused, _),) = cluster._remote(([(config, task, start, Pace(checkpoint_seconds=0.0))], {}, 0.0))
        got += events
        segments += 1
        if paused is None:
            timing = cluster._added(timing, events[-1].timing)
            break
        timing = cluster._added(timing, paused.timing)
        assert events[-1] is paused and sum(isinstance(e, Checkpoint) for e in events) == 1
        start = (paused.episodes, paused.state)
    assert segments > 3 and timing["steps"] == whole[-1].timing["steps"]
    for name in ("episodes.csv", "evals.csv", "policies.csv", "experts.csv"):
        assert text_of(got, name) == text_of(whole, name)


@pytest.mark.slow
def test_short_tasks_go_to_the_workers_in_groups():
    """The first task of a kind goes alone; once its time is known, the next go in units of about GROUP_SECONDS,
    at most a fair share of what is left; every task runs once and its events come in order."""
    from distributed import Client, LocalCluster

    config = quickstart(10)
    config = dataclasses.replace(config, seeds=tuple(range(40)))
    jobs = [(config, t, None, Pace()) for t in make_plan(config).tasks]
    got: dict[int, list] = {}
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as lc:
        with Client(lc) as client:
            sizes = []
            submit = client.submit

            def counted(fn, payload, **kw):
                sizes.append(len(payload[0]))
                return submit(fn, payload, **kw)

            client.submit = counted
            cluster._Units(client, jobs, lambda i, e: got.setdefault(i, []).append(e), "local:1").run()
    assert sorted(got) == list(range(len(jobs))) and sum(sizes) == len(jobs)
    assert sizes[0] == 1 and max(sizes) >= 10 and len(sizes) < len(jobs) / 4, sizes
    for i, events in got.items():
        assert sum(isinstance(e, Done) for e in events) == 1 and isinstance(events[-1], Done)
        assert text_of(events, "episodes.csv") == text_of(here_events(config, jobs[i][1]), "episodes.csv")


LONG = """\
name: long
mazes: [{root}/mazes/maze50.txt]
dynamics: {{slip: 0.1}}
rewards: {{step: -1, goal: 0}}
gamma: 1
episodes: 480000
max_steps: 3000
seeds: 1
eval_every: 8000
methods:
  q-learning: {{alpha: 0.5, epsilon: 0.3}}
"""


@pytest.mark.slow
def test_a_long_task_sends_its_rows_and_checkpoints_while_it_runs(tmp_path, spawn):
    """At the default segment and checkpoint period: one task of about ten seconds (held at its first checkpoint) sends
    rows and a checkpoint after its first segment, long before it ends (the checkpoint says how many rows it covers,
    and they are in the folder); the client stopped then resumes it on the cluster from that checkpoint, to the rows
    of --jobs 1."""
    config = write(tmp_path / "c.yaml", LONG.format(root=ROOT))
    held = {"MWURL_TEST_HOLD": "checkpoint written"}  # held there, however fast the machine ends the task
    process = spawn("run", config, "--out", tmp_path / "dask", "--cluster", "local:2", env=held)
    process.wait_for("moment: checkpoint written")
    folder = only(tmp_path / "dask")
    (path,) = list(folder.glob("checkpoints/*.ckpt"))
    covered = read_checkpoint(path, "q-learning/maze50/seed 0", 480000)
    assert (
        covered.rows["evals.csv"] >= 1
        and (folder / "evals.csv").read_text().count("\n") - 1 >= covered.rows["evals.csv"]
    )
    assert json.loads((folder / "manifest.json").read_text())["journal"]["lines"] == 0
    process.signal(signal.SIGINT)
    code, _, err = process.finish()
    assert "resume with: mwurl resume" in err, err
    resumed = cli("resume", folder, "--cluster", "local:2")
    assert resumed.exit_code == 0, resumed.output
    assert files(folder) == files(here(config, tmp_path / "here"))


@needs("distributed", "dask")
def test_a_unit_whose_workers_keep_dying_or_that_the_scheduler_cancelled_stops_the_run_in_one_line():
    """After its retries a unit's KilledWorker, and futures the scheduler cancelled when it lost this client, are
    the cluster lost (one line; the runner keeps the folder resumable), not a traceback."""
    from concurrent.futures import CancelledError

    from distributed import KilledWorker

    config = quickstart(5)
    task = make_plan(config).tasks[0]

    class Failed:
        def __init__(self, error):
            self.error = error

        def result(self):
            raise self.error

    for error, words in [
        (KilledWorker("k", "w", cluster.RETRIES), f"died {cluster.RETRIES + 1} times"),
        (CancelledError(), "lost"),
    ]:
        units = cluster._Units(None, [(config, task, None)], lambda i, e: None, "tcp://x:1")
        future = Failed(error)
        units.out[future] = [0]
        with pytest.raises(cluster.ClusterLost) as e:
            units.finished(future)
        assert words in str(e.value) and "\n" not in str(e.value)


@pytest.mark.slow
def test_a_local_cluster_keeps_no_more_than_a_few_units_it_sent():
    """distributed keeps each connection's recent messages for debugging, and a message to a worker holds a whole
    unit (its tasks, configs, maze texts): for local:N the scheduler keeps LOG_LENGTH of them per worker, not 1,000,
    and so does the client of what it sent the scheduler."""
    client, local = cluster.connect("local:1")
    try:
        client.wait_for_workers(1)
        streams = list(local.scheduler.stream_comms.values())
        assert streams and all(s.recent_message_log.maxlen == cluster.LOG_LENGTH for s in streams)
        assert client.scheduler_comm.recent_message_log.maxlen == cluster.LOG_LENGTH
    finally:
        client.close()
        local.close()
