"""Shared fixtures: tiny mazes as strings, small configs, temporary results folders, and `spawn`: a real `mwurl`
process that a test waits on by the lines it prints (never by the clock), ended in teardown whatever happened."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
from commands import PATIENCE, mwurl_command, wait_until  # noqa: F401 - the tests import them from here too
from hypothesis import settings
from moments import traced

ROOT = Path(__file__).resolve().parent.parent
#: Hypothesis keeps no example database (it would be a folder in the clone).
settings.register_profile("mwurl", database=None)
settings.load_profile("mwurl")
#: How long a test waits for an event before it calls the wait a hang: far longer than any event takes on a busy
#: machine, so that only a hang reaches it.
MAZES = sorted((ROOT / "mazes").glob("*.txt"))

CORRIDOR = "S.G\n"
GRIDWORLD4 = "GS..\n....\n....\n...G\n"


#: Three methods (reward-experts rated by the simulated person), two seeds, a fraction of a second each: the
#: evaluation at episode 0 comes long before a task's first checkpoint (2 s of compute).
THREE_METHODS = f"""\
name: {{name}}
mazes: [{ROOT}/mazes/open5.txt]
rewards: {{{{step: -1, goal: 0}}}}
episodes: 300
max_steps: 60
seeds: 2
eval_every: 20
methods:
  q-learning: {{{{alpha: 0.5}}}}
  grid-experts: {{{{}}}}
  reward-experts: {{{{feedback_every: 10}}}}
"""


def needs(module: str, extra: str):
    """A mark that skips a test, with the reason, where an optional extra is not installed (CI installs every
    extra and fails on any skip: see .ci/run)."""
    import importlib.util

    missing = importlib.util.find_spec(module) is None
    return pytest.mark.skipif(missing, reason=f"the {extra} extra is not installed: pip install -e '.[{extra}]'")


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


@pytest.fixture
def small_config(tmp_path: Path) -> Path:
    """A config of Q-learning on the 5x5 room: 3 seeds, 40 episodes."""
    return write(
        tmp_path / "small.yaml",
        f"""\
name: small
mazes: [{ROOT / "mazes" / "open5.txt"}]
rewards: {{step: -1, goal: 0}}
gamma: 1.0
episodes: 40
max_steps: 50
seeds: 3
eval_every: 10
methods:
  q-learning: {{alpha: 0.5, epsilon: 0.1}}
""",
    )


class Process:
    """A `mwurl` command started by `spawn`: its stderr read line by line as it comes (`wait_for`), its end."""

    def __init__(self, popen: subprocess.Popen):
        self.popen, self.lines, self.out = popen, [], ""
        self.changed = threading.Condition()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()
        self.out_reader = threading.Thread(target=self._read_out, daemon=True)
        self.out_reader.start()

    def _read(self) -> None:
        for line in self.popen.stderr:
            with self.changed:
                self.lines.append(line.rstrip("\n"))
                self.changed.notify_all()
        with self.changed:
            self.lines.append(None)  # the end of its stderr
            self.changed.notify_all()

    def _read_out(self) -> None:
        self.out = self.popen.stdout.read()

    def wait_for(self, text: str, count: int = 1, timeout: float = PATIENCE) -> str:
        """The `count`-th line of stderr that holds `text`, waited for; an AssertionError (with stderr) if the
        process ends without printing it, or after `timeout` seconds (a hang)."""
        until = time.monotonic() + timeout
        with self.changed:
            while True:
                found = [line for line in self.lines if line is not None and text in line]
                if len(found) >= count:
                    return found[count - 1]
                if self.lines and self.lines[-1] is None:
                    raise AssertionError(f"ended without {text!r}:\n" + "\n".join(self.lines[:-1]))
                if time.monotonic() > until:
                    raise AssertionError(f"no {text!r} within {timeout} s:\n" + "\n".join(map(str, self.lines)))
                self.changed.wait(1.0)

    def signal(self, signum: int) -> None:
        self.popen.send_signal(signum)

    def finish(self, timeout: float = PATIENCE) -> tuple[int, str, str]:
        """(exit code, stdout, stderr without the moment lines) once it ends."""
        code = self.popen.wait(timeout)
        self.reader.join(timeout)
        self.out_reader.join(timeout)
        said = [line for line in self.lines if line is not None and not line.startswith("moment: ")]
        return code, self.out, "\n".join(said) + ("\n" if said else "")

    def end(self) -> None:
        """Kill the command and every process it started (its process group), if any is left."""
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.popen.wait(PATIENCE)


@pytest.fixture
def spawn(tmp_path):
    """spawn(*args, env=None) -> Process: `mwurl ARGS` in a session of its own (so that its workers can be ended
    with it), saying its moments (tests/moments.py: the harness's hook); every one is ended in teardown, pass or
    fail."""
    started: list[Process] = []

    def start(*args, env: dict | None = None, cwd: Path | None = None) -> Process:
        inherited = {k: v for k, v in os.environ.items() if not k.startswith("MWURL_")}
        environment = traced({**inherited, **(env or {})})
        popen = subprocess.Popen(
            [*mwurl_command(), *map(str, args)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=environment,
            cwd=cwd or tmp_path,
            start_new_session=True,
        )
        started.append(Process(popen))
        return started[-1]

    yield start
    for process in started:
        process.end()


def _clone_state() -> tuple[str, list[str]]:
    """What a test must not change in the clone: git's view of it, and the user's results folder."""
    status = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True, cwd=ROOT).stdout
    return status, sorted(p.name for p in (ROOT / "results").iterdir())


@pytest.fixture(scope="session", autouse=True)
def nothing_written_into_the_clone():
    """Fails the session if a test left a file in the clone or a folder in its results/ (tests write in tmp_path)."""
    before = _clone_state()
    yield
    after = _clone_state()
    assert after == before, f"the tests changed the clone: git status / results/ before {before}, after {after}"
