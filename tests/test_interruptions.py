"""Every interruption clean, every resume exact: each defect once found, through the installed command at the
default checkpoint period, and a seeded schedule of signals from the harness in tests/interruptions.py."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import ROOT, THREE_METHODS, mwurl_command, write
from interruptions import _alive_in_session, files, run_schedule
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.config.load import load_config
from mwurl_cli.config.sweep import load_study
from mwurl_cli.run.runner import Interrupted, RunOptions, resume_experiment, run_experiment

ENV = {**{k: v for k, v in os.environ.items() if not k.startswith("MWURL_")}, "COLUMNS": "200"}

#: The issue's case: evaluations every 10 episodes, so most of the time is spent inside compiled calls.
COMPILED = f"""\
name: compiled
mazes: [{ROOT}/mazes/four-rooms.txt]
dynamics: {{slip: 0.1}}
episodes: 100000
eval_every: 10
max_steps: 300
seeds: 4
methods:
  q-learning: {{}}
  grid-experts: {{}}
"""

SHORT = THREE_METHODS.format(name="short")


def start(*args: str, out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [*mwurl_command(), *args, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=ENV,
    )


def wait_for(predicate, seconds: float = 60.0) -> None:
    deadline = time.time() + seconds
    while not predicate():
        assert time.time() < deadline, "timed out"
        time.sleep(0.01)


def one_line(err: str) -> str:
    said = [line for line in err.splitlines() if line.strip() and not line.startswith("[")]
    assert len(said) == 1 and "Traceback" not in err, err
    return said[0]


def folder_of(out: Path) -> Path:
    (run_dir,) = [p for p in out.iterdir() if not p.name.startswith(".")]
    return run_dir


@pytest.mark.slow
@pytest.mark.parametrize("moment", [0.6, 1.7, 3.1])
def test_ctrl_c_during_compiled_calls_with_one_job_stops_cleanly(tmp_path, moment):
    """Defect 1: the signal arrives while a kernel runs (`moment` seconds after the run's folder appears, however
    long a loaded machine takes to start the command); the run stops after that call, with one line."""
    config = write(tmp_path / "compiled.yaml", COMPILED)
    proc = start("run", str(config), "--jobs", "1", out=tmp_path / "out")
    wait_for(
        lambda: (tmp_path / "out").is_dir() and any(not p.name.startswith(".") for p in (tmp_path / "out").iterdir())
    )
    time.sleep(moment)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert one_line(err).startswith("interrupted: finished rows are kept in")
    assert "SystemError" not in err
    assert json.loads((folder_of(tmp_path / "out") / "manifest.json").read_text())["status"] == "interrupted"


@pytest.mark.slow
def test_ctrl_c_while_kernels_compile_from_an_empty_cache_is_not_swallowed(tmp_path):
    """Defect 6, compilation: the signal is acted on once the kernel being compiled is done (up to about 3 s here);
    it is neither lost nor a traceback, and the run resumes."""
    config = write(tmp_path / "short.yaml", SHORT)
    env = {**ENV, "NUMBA_CACHE_DIR": str(tmp_path / "empty-cache")}
    proc = subprocess.Popen(
        [*mwurl_command(), "run", str(config), "--out", str(tmp_path / "out"), "--jobs", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Exception ignored" not in err
    line = one_line(err)
    if "resume with" in line:
        done = subprocess.run(
            [*mwurl_command(), "resume", str(folder_of(tmp_path / "out"))],
            capture_output=True,
            text=True,
            env=ENV,
        )
        assert done.returncode == 0, done.stderr


def test_resume_before_the_first_checkpoint_writes_no_row_twice(tmp_path):
    """Defect 2: a task stopped after its evaluation at episode 0 but before any checkpoint, at the default period."""
    config = write(tmp_path / "short.yaml", SHORT)
    whole = run_experiment(load_config(config), tmp_path / "whole", RunOptions(jobs=1)).run_dir

    def stop_at_second_task(task, kind, n):
        if kind == "evals" and task.method == "grid-experts":
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(config), tmp_path / "stopped", RunOptions(jobs=1, progress=stop_at_second_task))
    assert not (e.value.run_dir / "checkpoints").exists()  # stopped before any checkpoint
    resume_experiment(e.value.run_dir, RunOptions(jobs=1))
    assert files(e.value.run_dir) == files(whole)


@pytest.mark.slow
def test_a_second_ctrl_c_stops_at_once_and_the_run_stays_resumable(tmp_path):
    """Defect 4: two SIGINTs a fraction of a second apart, with --jobs 2."""
    config = write(tmp_path / "short.yaml", SHORT.replace("episodes: 300", "episodes: 3000"))
    whole = run_experiment(load_config(config), tmp_path / "whole", RunOptions(jobs=2)).run_dir
    proc = start("run", str(config), "--jobs", "2", out=tmp_path / "out")
    wait_for(lambda: any((p / "episodes.csv").exists() for p in (tmp_path / "out").glob("short-*")))
    proc.send_signal(signal.SIGINT)
    time.sleep(0.05)
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.time() - sent < 2.0
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "resume with: mwurl resume" in err
    run_dir = folder_of(tmp_path / "out")
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "interrupted"
    wait_for(lambda: not _alive_in_session(proc.pid), 2.0)
    done = subprocess.run([*mwurl_command(), "resume", str(run_dir)], capture_output=True, text=True, env=ENV)
    assert done.returncode == 0, done.stderr
    assert files(run_dir) == files(whole)


#: A sweep of many short tasks (240 of about 15 ms), so that the pool hands each worker its next task ahead.
MANY_SHORT = f"""\
name: many
mazes: [{ROOT}/mazes/frozenlake8.txt]
dynamics: {{slip: 2/3}}
rewards: {{step: 0, goal: 1, hole: 0}}
episodes: 1000
max_steps: 100
eval_every: {{log: 10}}
seeds: 20
methods:
  q-learning: {{}}
sweep:
  params:
    methods.q-learning.alpha: [0.1, 0.3, 0.5]
    methods.q-learning.epsilon: [0.05, 0.1, 0.2, 0.3]
"""


@pytest.mark.slow
@pytest.mark.parametrize("signals, after", [(1, 0.2), (1, 0.6), (2, 0.3)])
def test_ctrl_c_among_short_tasks_handed_out_ahead_resumes_exactly(tmp_path, signals, after):
    """A worker holds a task it has not begun (handed ahead, see pool.SHORT_SECONDS) when Ctrl-C comes, once or
    twice: the run stops with one line, the task's rows are not half there, and the resume gives the same files."""
    config = write(tmp_path / "many.yaml", MANY_SHORT)
    whole = run_experiment(load_study(config), tmp_path / "whole", RunOptions(jobs=2)).run_dir
    proc = start("run", str(config), "--jobs", "2", out=tmp_path / "out")
    wait_for(lambda: any((p / "episodes.csv").exists() for p in (tmp_path / "out").glob("many-*")))
    time.sleep(after)
    for _ in range(signals):
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
    _, err = proc.communicate(timeout=30)
    run_dir = folder_of(tmp_path / "out")
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "resume with: mwurl resume" in err, err
    wait_for(lambda: not _alive_in_session(proc.pid), 2.0)
    done = subprocess.run([*mwurl_command(), "resume", str(run_dir)], capture_output=True, text=True, env=ENV)
    assert done.returncode == 0, done.stderr
    assert files(run_dir) == files(whole)
    assert (run_dir / "points.csv").read_bytes() == (whole / "points.csv").read_bytes()


def test_workers_end_with_a_killed_run(tmp_path):
    """Defect 5: SIGKILL of the main process, --jobs 2: no worker goes on computing."""
    config = write(tmp_path / "compiled.yaml", COMPILED)
    proc = start("run", str(config), "--jobs", "2", out=tmp_path / "out")
    wait_for(lambda: len([p for p in _alive_in_session(proc.pid) if int(p) != proc.pid]) >= 2)
    time.sleep(0.5)
    proc.kill()
    proc.communicate(timeout=30)
    wait_for(lambda: not _alive_in_session(proc.pid), 2.0)
    assert proc.returncode == -signal.SIGKILL and not _alive_in_session(proc.pid)


def test_stopped_before_the_folder_exists_writes_nothing(tmp_path):
    """Defect 6, the start: a Ctrl-C while the command starts up leaves no folder and prints one line."""
    config = write(tmp_path / "short.yaml", SHORT)
    proc = start("run", str(config), out=tmp_path / "out")
    time.sleep(0.15)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    line = one_line(err)
    out = tmp_path / "out"
    if line.startswith("interrupted before the run started"):
        assert not out.exists() or not [p for p in out.iterdir()]
    else:  # the folder was already made: then it is resumable
        assert "resume with" in line


@pytest.mark.slow
def test_stopped_while_figures_are_drawn_keeps_a_complete_run(tmp_path):
    """Defect 6, the end: SIGTERM after the last task (compare's figures): exit 143, one line, rows complete."""
    config = write(tmp_path / "short.yaml", SHORT)
    for attempt in range(3):  # the figures take about 1.5 s; the signal is sent within 10 ms of the run's end
        out = tmp_path / f"out-{attempt}"
        proc = start("compare", str(config), out=out)

        def complete(out: Path = out) -> bool:
            try:
                return json.loads((folder_of(out) / "manifest.json").read_text())["status"] == "complete"
            except (ValueError, OSError):
                return False

        wait_for(complete)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        if proc.returncode != 0:
            break
    assert proc.returncode == 143, err
    assert one_line(err).startswith("interrupted after the run: its rows are complete in")
    result = CliRunner().invoke(app, ["check", str(folder_of(out))])
    assert result.exit_code == 0, result.output


def test_check_a_sound_an_interrupted_and_a_damaged_folder(tmp_path):
    config = write(tmp_path / "short.yaml", SHORT)
    sound = run_experiment(load_config(config), tmp_path / "a", RunOptions(jobs=1)).run_dir
    result = CliRunner().invoke(app, ["check", str(sound)])
    assert result.exit_code == 0 and "complete; 6 runs, every row accounted for" in result.output

    def stop(task, kind, n):
        if kind == "done" and task.method == "grid-experts":
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(config), tmp_path / "b", RunOptions(jobs=1, progress=stop))
    result = CliRunner().invoke(app, ["check", str(e.value.run_dir)])
    assert result.exit_code == 1, result.output
    assert "3 of 6 runs finished" in result.output and f"resume with: mwurl resume {e.value.run_dir}" in result.output

    lines = (sound / "evals.csv").read_text().splitlines(keepends=True)
    (sound / "evals.csv").write_text("".join([*lines[:5], lines[4], *lines[5:]]))  # one row twice
    result = CliRunner().invoke(app, ["check", str(sound)])
    assert result.exit_code == 2
    assert (
        f"error: {sound / 'evals.csv'}:6: q-learning/open5/seed 0: evaluation point 60 where 80 was due"
        in result.output
    )


def test_a_damaged_folder_is_refused_by_compare_with_its_line(tmp_path):
    """Defect 3: duplicate rows, or seeds with different evaluation points, are one located line, exit 2."""
    config = write(tmp_path / "short.yaml", SHORT)
    run_dir = run_experiment(load_config(config), tmp_path / "a", RunOptions(jobs=1)).run_dir
    episodes = (run_dir / "episodes.csv").read_text().splitlines(keepends=True)
    (run_dir / "episodes.csv").write_text("".join([*episodes[:10], episodes[9], *episodes[10:]]))
    result = CliRunner().invoke(app, ["compare", str(run_dir)])
    assert result.exit_code == 2, result.output
    assert f"{run_dir / 'episodes.csv'}:11: q-learning/open5/seed 0: episode 8 where 9 was due" in result.output
    (run_dir / "episodes.csv").write_text("".join(episodes))
    evals = (run_dir / "evals.csv").read_text().splitlines(keepends=True)
    (run_dir / "evals.csv").write_text("".join([*evals[:3], *evals[4:]]))  # seed 0 loses one point
    result = CliRunner().invoke(app, ["compare", str(run_dir)])
    assert (
        result.exit_code == 2
        and "evals.csv:4: q-learning/open5/seed 0: evaluation point 60 where 40 was due" in result.output
    )


@pytest.mark.slow
def test_a_small_seeded_schedule_of_interruptions_resumes_exactly(tmp_path):
    """Eight interruptions (each signal, --jobs 1 and 2, run and compare) at the default checkpoint period; the long
    schedule is benchmarks/interruptions.py. A failing line names the seed and trial that replay it."""
    outcomes = run_schedule(seed=7, n=8, base=tmp_path, log=lambda line: None)
    problems = [f"{o.trial} at {o.moment}: {o.problem}" for o in outcomes if o.problem]
    assert not problems, "\n".join(problems)
