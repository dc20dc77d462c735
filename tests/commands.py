"""The command line as the tests drive it, one meaning per name (plain functions, no pytest: the benchmarks use
them too):

- `mwurl_command()`: the installed `mwurl` beside this Python, as a list for subprocess;
- `command(*args)`: that command in a process of its own, as a user runs it -> (exit code, stdout, stderr);
- `wait_until(condition, what)`: `condition()` polled until it is true (the one place a test polls);
- `cli(*args)`: the same command line in this process (typer's runner) -> its Result, without a process's start-up;
- `one_error(code, text, *words)`: the one line a refusal prints (exit code 2, "error: ...", no traceback), which
  must contain each of `words`; lines of progress (they begin with "[") are passed over; `refused(result, *words)`
  is the same for a `cli` Result.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

#: How long a command may take before a test calls it hung (seconds): only a hang reaches it.
PATIENCE = 300


def mwurl_command() -> list[str]:
    exe = Path(sys.executable).with_name("mwurl")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "mwurl_cli"]


def command(*args: Any, env: dict | None = None, cwd: Path | None = None, timeout: float = PATIENCE):
    done = subprocess.run(
        [*mwurl_command(), *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout
    )
    return done.returncode, done.stdout, done.stderr


def cli(*args: Any, env: dict | None = None):
    from typer.testing import CliRunner

    from mwurl_cli.cli import app

    return CliRunner().invoke(app, [str(a) for a in args], env=env)


def one_error(code: int, text: str, *words: str) -> str:
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith("[")]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), text
    assert "Traceback" not in text
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def names(line: str, *words: str) -> bool:
    """Whether an error line says every one of `words` (a test asserts it: `assert names(refused(result), ...)`)."""
    return all(word in line for word in words)


def refused(result: Any, *words: str) -> str:
    return one_error(result.exit_code, result.output, *words)


def wait_until(condition, what: str, timeout: float = PATIENCE, every: float = 0.02):
    """Poll `condition()` until it gives something true and return that; only a hang reaches `timeout` (it fails,
    saying `what` never happened). The one place tests wait for an event they cannot be told of."""
    until = time.monotonic() + timeout
    while not (value := condition()):
        assert time.monotonic() < until, f"{what}: not within {timeout:g} s"
        time.sleep(every)
    return value
