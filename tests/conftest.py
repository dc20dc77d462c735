"""Shared fixtures: tiny mazes as strings, small configs, and temporary results folders."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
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


def mwurl_command() -> list[str]:
    """The installed `mwurl` beside this Python, as a user runs it (or `python -m mwurl_cli` without one)."""
    exe = Path(sys.executable).with_name("mwurl")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "mwurl_cli"]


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
