"""The human-feedback session in a real pseudo-terminal, typed as a person would, and its exact resume and replay."""

from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path

import pexpect
import pytest
from conftest import PATIENCE, ROOT, mwurl_command, write
from moments import traced

CONFIG = ROOT / "configs" / "human-feedback.yaml"
PROMPT = r"rating for round (\d+)/20 \[-1\.\.1, s, q, \?\]: "
COMPARED = ("episodes.csv", "evals.csv", "diagnostics.csv", "policies.csv")


_CHILDREN: list[pexpect.spawn] = []


def spawn(*args: str, moments: bool = False) -> pexpect.spawn:
    """The command in a pseudo-terminal of 50 x 120, as a person runs it (saying its moments where asked: the
    harness's hook, tests/moments.py); ended after the test (see below)."""
    cmd = mwurl_command()
    env = {**os.environ, "COLUMNS": "120", "LINES": "50", "TERM": "xterm"}
    env = traced(env) if moments else env
    child = pexpect.spawn(cmd[0], [*cmd[1:], *args], env=env, encoding="utf-8", timeout=PATIENCE, dimensions=(50, 120))
    _CHILDREN.append(child)
    return child


@pytest.fixture(autouse=True)
def _end_children():
    """Every session a test started is ended, pass or fail."""
    yield
    while _CHILDREN:
        child = _CHILDREN.pop()
        if child.isalive():
            child.terminate(force=True)


def feedback_rows(run_dir: Path) -> list[tuple]:
    """feedback.csv without its time column (the only column that differs between a session and its replay)."""
    rows = list(csv.reader(open(run_dir / "feedback.csv")))
    return [tuple(r[:-1]) for r in rows]


def ratings_of(run_dir: Path) -> list[str]:
    rows = list(csv.DictReader(open(run_dir / "feedback.csv")))
    return [r["rating"] for r in rows if r["strategy"] == "task"]


def same_results(a: Path, b: Path) -> None:
    for name in COMPARED:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert feedback_rows(a) == feedback_rows(b)


@pytest.mark.slow
def test_a_person_rates_quits_resumes_and_the_session_replays(tmp_path):
    out = tmp_path / "session"
    child = spawn("run", str(CONFIG), "--out", str(out))
    child.expect("rate the agent")
    child.expect("round 1 of 20")
    child.expect("strategy weights:")
    child.expect(PROMPT)
    for bad in ("abc", "2", "-1.5", "nan", "inf", ""):
        child.sendline(bad)
        child.expect("not accepted")
        child.expect(PROMPT)
        assert child.match.group(1) == "1"  # the same question again
    child.sendline("?")
    child.expect("skip this round: no weight changes")
    child.expect(PROMPT)
    accepted = []
    for typed, stored in (("0.5", "0.5"), ("  -1 ", "-1.0"), ("s", ""), ("+.3", "0.3"), ("1.", "1.0")):
        child.sendline(typed)
        accepted.append(stored)
        child.expect(PROMPT)
    assert child.match.group(1) == "6"
    child.sendline("q")
    child.expect("session saved in (.*); continue it with: mwurl resume")
    child.expect(pexpect.EOF)
    child.close()
    assert child.exitstatus == 0
    (run_dir,) = list(out.iterdir())
    assert ratings_of(run_dir) == accepted  # exactly the accepted ratings, nothing for the round that was quit

    # Resume: round 6 comes back, then Ctrl-D at the prompt saves again; a second resume finishes the session.
    child = spawn("resume", str(run_dir))
    child.expect(PROMPT)
    assert child.match.group(1) == "6"
    child.sendline("-0.2")
    accepted.append("-0.2")
    child.expect(PROMPT)
    child.sendeof()
    child.expect("session saved")
    child.expect(pexpect.EOF)
    child.close()
    assert ratings_of(run_dir) == accepted
    child = spawn("resume", str(run_dir))  # the command the line names; run --resume above
    for r in range(7, 21):
        child.expect(PROMPT)
        assert child.match.group(1) == str(r)
        value = f"{(r % 5) / 5 - 0.4:.1f}"
        child.sendline(value)
        accepted.append(str(float(value)))
    child.expect("results: ")
    child.expect(pexpect.EOF)
    child.close()
    assert child.exitstatus == 0
    assert ratings_of(run_dir) == accepted and len(accepted) == 20

    # The same ratings typed without interruption (a pipe: one per line, no drawing) give the same results.
    typed = "\n".join("s" if a == "" else a for a in accepted) + "\n"
    done = subprocess.run(
        [*mwurl_command(), "run", str(CONFIG), "--out", str(tmp_path / "straight")],
        input=typed,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    (straight,) = list((tmp_path / "straight").iterdir())
    same_results(run_dir, straight)

    # And its replay, without a person.
    done = subprocess.run(
        [
            *mwurl_command(),
            "run",
            str(CONFIG),
            "--out",
            str(tmp_path / "replay"),
            "--feedback",
            "replay",
            "--set",
            f"methods.reward-experts.replay_file={run_dir / 'feedback.csv'}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, done.stderr
    (replay,) = list((tmp_path / "replay").iterdir())
    same_results(run_dir, replay)


@pytest.mark.slow
def test_ctrl_c_in_the_middle_of_a_round_and_at_the_prompt_leave_a_resumable_session(tmp_path):
    """A round long enough to be interrupted while the agent learns (20,000 episodes of a random walk)."""
    config = write(
        tmp_path / "long.yaml",
        CONFIG.read_text()
        .replace("feedback_every: 5", "feedback_every: 20000")
        .replace("episodes: 100", "episodes: 40000")
        .replace("eval_every: 5", "eval_every: 20000")
        .replace("epsilon: 0.1", "epsilon: 1.0")
        .replace("mazes/cliff.txt", str(ROOT / "mazes" / "four-rooms.txt"))
        .replace("max_steps: 100", "max_steps: 500"),
    )
    out = tmp_path / "out"
    child = spawn("run", str(config), "--out", str(out), moments=True)
    child.expect("moment: kernel call")  # the first round's 20,000 episodes, one compiled call
    child.sendintr()
    child.expect("interrupted: finished rows are kept in .*resume with: mwurl resume")
    child.expect(pexpect.EOF)
    child.close()
    assert child.exitstatus == 130
    (run_dir,) = list(out.iterdir())
    assert not (run_dir / "feedback.csv").exists() or ratings_of(run_dir) == []  # no round was finished
    child = spawn("resume", str(run_dir))
    child.expect(r"rating for round (\d+)/2 ", timeout=120)
    assert child.match.group(1) == "1"
    child.sendintr()  # Ctrl-C at the prompt
    child.expect("resume with")
    child.expect(pexpect.EOF)
    child.close()
    assert child.exitstatus == 130
    child = spawn("resume", str(run_dir))
    child.expect(r"rating for round 1/2 ", timeout=120)
    child.sendline("1")
    child.expect(r"rating for round 2/2 ", timeout=120)
    child.sendline("-1")
    child.expect(pexpect.EOF, timeout=120)
    child.close()
    assert child.exitstatus == 0
    assert ratings_of(run_dir) == ["1.0", "-1.0"]


@pytest.mark.parametrize(
    "args, words",
    [
        (
            ["--feedback", "telepathy"],
            "error: mwurl run: Invalid value for '--feedback': 'telepathy' is not one of 'human', 'oracle', 'replay'",
        ),
    ],
)
def test_bad_feedback_option(args, words, tmp_path):
    done = subprocess.run(
        [*mwurl_command(), "run", str(CONFIG), "--out", str(tmp_path), *args], capture_output=True, text=True
    )
    assert done.returncode == 2 and words in done.stderr and "Traceback" not in done.stderr
