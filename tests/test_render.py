"""What the terminal shows: a maze, a policy, and one episode drawn on the maze (full and compact)."""

from __future__ import annotations

import numpy as np
from conftest import ROOT

from mwurl_cli.face.render import episode_facts, render_episode, render_maze, render_weights
from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import Dynamics, build_mdp

UP, RIGHT, DOWN, LEFT = range(4)


def test_maze_two_characters_per_cell():
    text = render_maze(parse_maze("S.G\n.H#\n")).plain.splitlines()
    assert text == ["S · G ", "· H ██"]


def test_episode_marks_path_bumps_and_entered_cells():
    mdp = build_mdp(parse_maze("S..\n#.G\n"), Dynamics())
    s = mdp.state_of_cell
    trace = np.array([[s[0, 0], UP, 0], [s[0, 0], RIGHT, 0], [s[0, 1], DOWN, 0], [s[1, 1], RIGHT, 0]])
    facts = episode_facts(mdp, trace)
    assert facts == {"steps": 4, "bumps": 1, "holes": 0, "cliff_falls": 0, "goal": 1}
    lines = render_episode(mdp, trace, width=80).plain.splitlines()
    assert lines[0] == "→!↓ · "  # last move tried from S was right, after a bump; then down
    assert lines[1] == "██→ G*"


def test_episode_is_compact_when_the_maze_is_wider_than_the_terminal():
    mdp = build_mdp(load_maze(ROOT / "mazes" / "cliff.txt"), Dynamics(cliff="teleport"))
    s = mdp.state_of_cell
    trace = np.array([[s[3, 0], RIGHT, 0]])  # into the cliff
    lines = render_episode(mdp, trace, width=20).plain.splitlines()
    assert all(len(line) == 12 for line in lines)
    assert lines[3] == "→C" + "C" * 9 + "G"
    assert episode_facts(mdp, trace)["cliff_falls"] == 1


def test_weights_as_bars():
    text = render_weights({"task": 0.75, "safety": 0.25}, width=8).plain.splitlines()
    assert text == ["  task   ██████░░ 0.750", "  safety ██░░░░░░ 0.250"]
