"""Every interruption clean, every resume exact: each defect once found, through the installed command at the
default checkpoint period, and a seeded schedule of signals from the harness in tests/interruptions.py."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT, THREE_METHODS, mwurl_command, wait_until, write
from interruptions import _alive_in_session, files, run_readers, run_schedule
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


def one_line(err: str) -> str:
    said = [line for line in err.splitlines() if line.strip() and not line.startswith("[")]
    assert len(said) == 1 and "Traceback" not in err, err
    return said[0]


def folder_of(out: Path) -> Path:
    (run_dir,) = [p for p in out.iterdir() if not p.name.startswith(".")]
    return run_dir


def ended(session: int) -> None:
    """Wait until no process of the command's session is left (a hang fails it)."""
    wait_until(lambda: not _alive_in_session(session), "every process of the command's session ends")


#: One method whose chunks grow (no evaluation between the start and the end): a call's episodes double until it
#: takes a quarter of the default half-second chunk, so from about the 15th call on each lasts 0.25-1 s, and a
#: signal sent as one begins lands inside it (the test's reaction, not the kernel's length, is what a busy machine
#: slows: it reacts in milliseconds).
LONG_CALLS = f"""\
name: calls
mazes: [{ROOT}/mazes/four-rooms.txt]
dynamics: {{slip: 0.1}}
episodes: 2000000
eval_every: 2000000
max_steps: 300
seeds: 1
methods:
  grid-experts: {{}}
"""


@pytest.mark.slow
@pytest.mark.parametrize("calls", [15, 17, 20])
def test_ctrl_c_during_a_compiled_call_with_one_job_stops_cleanly(tmp_path, spawn, calls):
    """Defect 1: the signal arrives while a kernel runs; the run stops after that call, with one line. Where it
    arrived is read from the command's own moments, in the order it said them: its handler runs at the first Python
    line after the compiled call, so "signal 2" comes between the `calls`-th "kernel call" and its "kernel
    returned" exactly when the signal came before the call returned."""
    config = write(tmp_path / "calls.yaml", LONG_CALLS)
    process = spawn("run", config, "--jobs", "1", "--out", tmp_path / "out", env=ENV)
    process.wait_for("moment: kernel call", count=calls)
    process.signal(signal.SIGINT)
    code, _, err = process.finish()
    assert code == 130, err
    assert one_line(err).startswith("interrupted: finished rows are kept in")
    assert "SystemError" not in err
    said = [line for line in process.lines if line is not None and line.startswith("moment: ")]
    begun = [i for i, line in enumerate(said) if line == "moment: kernel call"]
    assert len(begun) == calls  # it stopped after that call
    assert said[begun[-1] + 1 : begun[-1] + 3] == ["moment: signal 2", "moment: kernel returned"], said[-6:]
    assert json.loads((folder_of(tmp_path / "out") / "manifest.json").read_text())["status"] == "interrupted"


@pytest.mark.slow
def test_ctrl_c_while_kernels_compile_from_an_empty_cache_is_not_swallowed(tmp_path, spawn):
    """Defect 6, compilation: the signal, sent while the warm-up compiles the kernels (an empty cache), is acted on
    once the kernel being compiled is done; it is neither lost nor a traceback, and the run resumes."""
    config = write(tmp_path / "short.yaml", SHORT)
    env = {**ENV, "NUMBA_CACHE_DIR": str(tmp_path / "empty-cache")}
    process = spawn("run", config, "--out", tmp_path / "out", "--jobs", "1", env=env)
    process.wait_for("moment: kernels")
    process.signal(signal.SIGINT)
    code, _, err = process.finish()
    assert code == 130 and "Exception ignored" not in err, err
    assert "moment: task" not in process.lines  # stopped in the warm-up, before the first task
    assert "resume with" in one_line(err)
    done = subprocess.run([*mwurl_command(), "resume", str(folder_of(tmp_path / "out"))], capture_output=True, env=ENV)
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
def test_a_second_ctrl_c_stops_at_once_and_the_run_stays_resumable(tmp_path, spawn):
    """Defect 4: two SIGINTs, with --jobs 2: the second stops the command at once (the moments say which way it
    stopped), the folder is marked, no worker is left, and the resume is exact."""
    config = write(tmp_path / "short.yaml", SHORT.replace("episodes: 300", "episodes: 3000"))
    whole = run_experiment(load_config(config), tmp_path / "whole", RunOptions(jobs=2)).run_dir
    process = spawn("run", config, "--jobs", "2", "--out", tmp_path / "out", env=ENV)
    process.wait_for("moment: folder made")
    process.wait_for("moment: kernel call")
    process.signal(signal.SIGINT)
    process.wait_for("moment: signal 2")
    process.signal(signal.SIGINT)
    code, _, err = process.finish()
    assert code == 130 and "Traceback" not in err and "resume with: mwurl resume" in err, err
    assert "moment: stopping now" in process.lines
    run_dir = folder_of(tmp_path / "out")
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "interrupted"
    ended(process.popen.pid)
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
@pytest.mark.parametrize("signals, after", [(1, 5), (1, 40), (2, 20)])
def test_ctrl_c_among_short_tasks_handed_out_ahead_resumes_exactly(tmp_path, spawn, signals, after):
    """A worker holds a task it has not begun (handed ahead, see pool.SHORT_SECONDS) when Ctrl-C comes (after
    `after` tasks are done), once or twice: the run stops with one line, and the resume gives the same files."""
    config = write(tmp_path / "many.yaml", MANY_SHORT)
    whole = run_experiment(load_study(config), tmp_path / "whole", RunOptions(jobs=2)).run_dir
    process = spawn("run", config, "--jobs", "2", "--out", tmp_path / "out", env=ENV)
    process.wait_for("moment: task done", count=after)
    for k in range(signals):
        process.signal(signal.SIGINT)
        if k + 1 < signals:
            process.wait_for("moment: signal 2")
    code, _, err = process.finish()
    run_dir = folder_of(tmp_path / "out")
    assert code == 130 and "Traceback" not in err and "resume with: mwurl resume" in err, err
    ended(process.popen.pid)
    done = subprocess.run([*mwurl_command(), "resume", str(run_dir)], capture_output=True, text=True, env=ENV)
    assert done.returncode == 0, done.stderr
    assert files(run_dir) == files(whole)
    assert (run_dir / "points.csv").read_bytes() == (whole / "points.csv").read_bytes()


@pytest.mark.slow
def test_workers_end_with_a_killed_run(tmp_path, spawn):
    """Defect 5: SIGKILL of the main process, --jobs 2, while its workers compute: no worker goes on."""
    config = write(tmp_path / "compiled.yaml", COMPILED)
    process = spawn("run", config, "--jobs", "2", "--out", tmp_path / "out", env=ENV)
    process.wait_for("moment: kernel call")  # a worker is inside a kernel
    assert len(_alive_in_session(process.popen.pid)) >= 3  # the command and its two workers
    process.signal(signal.SIGKILL)
    code, _, _ = process.finish()
    assert code == -signal.SIGKILL
    ended(process.popen.pid)


def test_stopped_before_the_folder_exists_writes_nothing(tmp_path, spawn):
    """Defect 6, the start: a Ctrl-C while the command starts up (held there until the signal comes) leaves no
    folder and prints one line."""
    config = write(tmp_path / "short.yaml", SHORT)
    process = spawn("run", config, "--out", tmp_path / "out", env={**ENV, "MWURL_TEST_HOLD": "started"})
    process.wait_for("moment: started")
    process.signal(signal.SIGINT)
    code, _, err = process.finish()
    assert code == 130, err
    assert one_line(err) == "interrupted before the run started; nothing was written"
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_stopped_while_figures_are_drawn_keeps_a_complete_run(tmp_path, spawn):
    """Defect 6, the end: SIGTERM while compare draws the figures (held there until it comes): exit 143, one line,
    the rows complete."""
    config = write(tmp_path / "short.yaml", SHORT)
    process = spawn("compare", config, "--out", tmp_path / "out", env={**ENV, "MWURL_TEST_HOLD": "drawing"})
    process.wait_for("moment: drawing")
    process.signal(signal.SIGTERM)
    code, _, err = process.finish()
    assert code == 143, err
    assert one_line(err).startswith("interrupted after the run: its rows are complete in")
    result = CliRunner().invoke(app, ["check", str(folder_of(tmp_path / "out"))])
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
    """Two interruptions (one SIGINT, two SIGINTs; run or compare, at seeded moments) at the default checkpoint
    period: the harness of benchmarks/interruptions.py, whose long schedule sends every signal at every moment.
    SIGTERM and SIGKILL are sent by test_resume's stopped-subprocess tests, --jobs 2 among short tasks below. A failing
    line names the seed and trial that replay it."""
    outcomes = run_schedule(seed=7, n=2, base=tmp_path, log=lambda line: None)
    problems = [f"{o.trial} at {o.moment}: {o.problem}" for o in outcomes if o.problem]
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_a_small_seeded_round_of_signals_during_the_readers_leaves_every_folder_intact(tmp_path):
    """Five signals at seeded moments of report, plot, compare, export and status --watch (the benchmark's
    --readers round): each ends with 0 or its code and at most one line, and its folder is as it was but for whole
    files of the command's own."""
    problems = run_readers(seed=3, n=5, base=tmp_path, log=lambda line: None)
    assert not problems, "\n".join(problems)


def test_a_second_signal_that_lands_inside_a_write_still_marks_the_folder_and_says_where_it_is(tmp_path, monkeypatch):
    """The second signal's callbacks run wherever the main thread was: inside a write, closing that file raises
    (a reentrant call). The folder is still marked interrupted and the stop's line still names it (CI once printed
    'interrupted before the run started' for a sweep 20 tasks in)."""
    from mwurl_cli import signals
    from mwurl_cli.run.writer import FolderWriter

    config = write(tmp_path / "three.yaml", THREE_METHODS.format(name="three"))
    said: list[tuple[Path, int]] = []

    def second_signal(task, kind, n):
        if kind != "done":
            return
        monkeypatch.setattr(FolderWriter, "close", lambda self: (_ for _ in ()).throw(RuntimeError("reentrant call")))
        for callback in reversed(list(signals._state.urgent)):  # what signals._handle does before os._exit
            try:
                callback(signal.SIGINT)
            except BaseException:  # noqa: BLE001 - as _handle: a failing callback must not stop the others
                pass
        monkeypatch.undo()
        raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(
            load_config(config),
            tmp_path / "out",
            RunOptions(jobs=1, progress=second_signal, urgent=lambda d, s: said.append((d, s))),
        )
    assert said == [(e.value.run_dir, signal.SIGINT)]
    assert json.loads((e.value.run_dir / "manifest.json").read_text())["status"] == "interrupted"
