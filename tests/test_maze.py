"""Maze parsing: the bundled mazes, and every kind of bad maze with its file:line:col."""

from __future__ import annotations

import pytest
from conftest import MAZES, write
from hypothesis import given, settings
from hypothesis import strategies as st

from mwurl_cli.errors import MwurlError
from mwurl_cli.model.maze import load_maze, parse_maze


@pytest.mark.parametrize("path", MAZES, ids=lambda p: p.stem)
def test_bundled_mazes_parse(path):
    maze = load_maze(path)
    assert maze.cell(*maze.start) == "S"
    assert maze.cells("G")
    assert all(len(row) == maze.width for row in maze.rows)


def test_bundled_mazes_are_the_ones_promised():
    names = {p.stem for p in MAZES}
    assert {"open5", "maze10", "four-rooms", "cliff", "dyna-maze", "frozenlake4", "frozenlake8", "tiny"} <= names
    assert (load_maze(MAZES[0].parent / "cliff.txt").height, load_maze(MAZES[0].parent / "cliff.txt").width) == (4, 12)
    assert (
        load_maze(MAZES[0].parent / "dyna-maze.txt").height,
        load_maze(MAZES[0].parent / "dyna-maze.txt").width,
    ) == (6, 9)
    tiny = load_maze(MAZES[0].parent / "tiny.txt")
    assert sum(ch in ".S" for row in tiny.rows for ch in row) <= 4


def test_frozenlake_letters_and_outside_is_wall():
    maze = parse_maze("SF\nHG\n")
    assert maze.rows == ("S.", "HG")
    assert maze.cell(-1, 0) == "#" and maze.cell(0, 2) == "#"


@pytest.mark.parametrize(
    "text, where, words",
    [
        ("S.X\n..G\n", "m.txt:1:3", "unknown cell 'X'"),
        ("S.\t\n..G\n", "m.txt:1:3", "tab"),
        ("S..\n.G\n", "m.txt:2:3", "ragged row"),
        ("", "m.txt", "empty"),
        ("\n\n  \n", "m.txt", "empty"),
        ("...\n..G\n", "m.txt:1:1", "no start"),
        ("S..\n.SG\n", "m.txt:2:2", "second start"),
        ("S..\n...\n", "m.txt:1:1", "no goal"),
        ("S#.\n##G\n", "m.txt:1:1", "no goal is reachable"),
        ("SH.\nHHG\n", "m.txt:1:1", "no goal is reachable"),
        ("S..\n\n..G\n", "m.txt:2:1", "empty row"),
    ],
)
def test_bad_maze_names_the_place(text, where, words):
    with pytest.raises(MwurlError) as e:
        parse_maze(text, "m.txt")
    assert str(e.value).startswith(where + ":") or str(e.value).startswith(where + " ")
    assert words in str(e.value)


def test_bad_files(tmp_path):
    (tmp_path / "bin.txt").write_bytes(b"S\x00G\n")
    (tmp_path / "latin.txt").write_bytes(b"S.G\n.\xe9.\n")
    for name, words in [
        ("bin.txt", "binary"),
        ("latin.txt", "latin.txt:2:2: not UTF-8"),
        ("none.txt", "no such maze file"),
    ]:
        with pytest.raises(MwurlError, match=words):
            load_maze(tmp_path / name)
    with pytest.raises(MwurlError, match="is a directory"):
        load_maze(tmp_path)


def test_windows_line_endings_and_trailing_blank_lines(tmp_path):
    maze = load_maze(write(tmp_path / "crlf.txt", "S.\r\n.G\r\n\r\n"))
    assert maze.rows == ("S.", ".G")


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="#.FSGHC\n\t xé", max_size=60))
def test_random_text_raises_only_mwurl_error(text):
    try:
        maze = parse_maze(text)
    except MwurlError:
        return
    assert maze.cells("S") == [maze.start]
