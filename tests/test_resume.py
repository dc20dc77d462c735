"""Interruption and resume: a real `mwurl run` stopped by SIGINT or SIGKILL, resumed, equals an uninterrupted run."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT, mwurl_command, wait_until, write
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.config.load import load_config
from mwurl_cli.errors import MwurlError
from mwurl_cli.run.runner import Interrupted, RunOptions, resume_experiment, run_experiment
from mwurl_cli.run.task_loop import Pace

#: Long enough (several seconds) to be stopped in the middle; every method, so every kind of state is checkpointed.
CONFIG = f"""\
name: long
mazes: [{ROOT}/mazes/four-rooms.txt]
rewards: {{step: -1, goal: 0}}
episodes: 2000
max_steps: 150
seeds: 2
eval_every: 50
methods:
  q-learning: {{alpha: 0.5}}
  policy-experts: {{update: exp, signal: q-pi}}
  grid-experts: {{}}
  reward-experts: {{feedback_every: 20}}
  actor-critic: {{}}
"""
FILES = ("episodes.csv", "evals.csv", "experts.csv", "feedback.csv", "diagnostics.csv", "policies.csv", "config.yaml")


def files(run_dir: Path) -> dict[str, bytes]:
    return {name: (run_dir / name).read_bytes() for name in FILES}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("ref")
    config = write(base / "long.yaml", CONFIG)
    return config, run_experiment(load_config(config), base / "results", RunOptions(jobs=2)).run_dir


@pytest.mark.slow
def test_reruns_and_jobs_give_byte_identical_csvs(reference, tmp_path):
    config, ref = reference
    one = run_experiment(load_config(config), tmp_path, RunOptions(jobs=1)).run_dir
    assert files(one) == files(ref)


@pytest.mark.slow
def test_in_process_interrupt_then_resume_is_exact(reference, tmp_path, monkeypatch):
    config, ref = reference
    seen = [0]

    def stop_after(task, kind, n):
        seen[0] += n
        if seen[0] > 7000:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(config), tmp_path, RunOptions(jobs=1, progress=stop_after, pace=Pace(0.0)))
    run_dir = e.value.run_dir
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "interrupted"
    assert any((run_dir / "checkpoints").iterdir())
    result = resume_experiment(run_dir, RunOptions(jobs=1))
    starts = result.starts
    assert any(k > 0 for k in starts.values())  # continued from checkpoints, not from scratch
    assert files(run_dir) == files(ref)
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "complete"
    assert not (run_dir / "checkpoints").exists()
    with pytest.raises(MwurlError, match="already complete"):
        resume_experiment(run_dir)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "SIGKILL"])
def test_stopped_subprocess_resumes_to_the_uninterrupted_rows(reference, tmp_path, how, spawn):
    config, ref = reference
    env = {**os.environ, "COLUMNS": "150"}  # the default checkpoint period: what users get
    process = spawn("run", config, "--out", tmp_path / "out", "--jobs", "2", env=env)
    # Stop it at a seeded moment while policy-experts (the slow part, 41 evaluations per seed) is running.
    target = 2 * 41 + random.Random(how).randint(5, 70)  # seeded: a failure repeats

    def far_enough() -> bool:
        evals = list((tmp_path / "out").glob("*/evals.csv"))
        return process.popen.poll() is not None or bool(evals and evals[0].read_text().count("\n") > target)

    wait_until(far_enough, f"{target} evaluation rows")
    os.killpg(process.popen.pid, getattr(signal, how))
    code, out, err = process.finish()
    (run_dir,) = list((tmp_path / "out").iterdir())
    assert code != 0, "the run finished before the signal: make CONFIG longer"
    if how in ("SIGINT", "SIGTERM"):
        assert code == (130 if how == "SIGINT" else 143), err
        assert "Traceback" not in err and f"resume with: mwurl resume {run_dir}" in err
        assert json.loads((run_dir / "manifest.json").read_text())["status"] == "interrupted"
    else:
        assert code == -signal.SIGKILL
    done = subprocess.run(
        [*mwurl_command(), "resume", str(run_dir), "--jobs", "2"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert files(run_dir) == files(ref)


@pytest.mark.slow
def test_resume_errors_through_the_cli(reference, tmp_path):
    _, ref = reference
    result = CliRunner().invoke(app, ["resume", str(ref)])
    assert result.exit_code == 2 and "already complete; nothing to resume" in result.output
    result = CliRunner().invoke(app, ["resume", str(tmp_path)])
    assert result.exit_code == 2 and "not a results folder" in result.output
    result = CliRunner().invoke(app, ["resume", str(ref), str(ROOT / "configs" / "quickstart.yaml")])
    assert result.exit_code == 2 and "unexpected extra argument" in result.output.lower()
    result = CliRunner().invoke(app, ["run", str(ref)])
    assert result.exit_code == 2 and f"{ref}: is a folder; give a config file" in result.output
    assert f"mwurl resume {ref}" in result.output


@pytest.mark.slow
def test_a_long_stretch_between_evaluations_checkpoints_inside_and_resumes_exactly(tmp_path, monkeypatch):
    """eval_every as long as the run: the stretch is cut into chunks, whose rows and checkpoints keep coming; the
    files equal those of a run cut differently, and a run stopped inside the stretch resumes to the same files."""
    config = write(
        tmp_path / "one-stretch.yaml",
        CONFIG.replace("eval_every: 50", "eval_every: 2000").replace("episodes: 2000", "episodes: 150"),
    )
    whole = run_experiment(load_config(config), tmp_path / "whole", RunOptions(jobs=1)).run_dir
    every = Pace(checkpoint_seconds=0.0, chunk_seconds=0.0)  # one episode per call, a checkpoint after each
    cut = run_experiment(load_config(config), tmp_path / "cut", RunOptions(jobs=1, pace=every)).run_dir
    assert files(cut) == files(whole)
    seen = [0]

    def stop_after(task, kind, n):
        seen[0] += n
        if seen[0] > 350:  # inside the third task's only stretch
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(config), tmp_path / "stopped", RunOptions(jobs=1, progress=stop_after, pace=every))
    result = resume_experiment(e.value.run_dir, RunOptions(jobs=1))
    starts = result.starts
    assert any(0 < k < 150 for k in starts.values())  # continued from inside the stretch
    assert files(result.run_dir) == files(whole)
