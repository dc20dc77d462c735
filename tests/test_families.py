"""Maze families: the same entry gives the same bytes (pinned, so a NumPy or mwurl release that changed them is
caught), every maze has a path from start to goal, a perfect maze is a tree, and every bad entry is one line."""

from __future__ import annotations

import hashlib

import pytest
from commands import cli, names, refused
from conftest import write
from hypothesis import given, settings
from hypothesis import strategies as st

from mwurl_cli.model.families import Family, _distances, generate
from mwurl_cli.model.maze import parse_maze

#: sha256 of the mazes' texts joined: these bytes are what configs and `mwurl maze generate` have always made.
PINNED = {
    Family("perfect", 11, 11, count=50): "7cd13554b596d5d9694e495052acc4b2a6eb20a00f0b48f32a6d59c7497d24ee",
    Family(
        "rooms", 11, 11, count=5, rooms=3, extra=0.2
    ): "531aa5d43b660cc03df2f544ff2ec85f97617e42064ce133452b492855788711",
    Family("open", 8, 8, count=5, start="random", goal="far"): (
        "9271bccee838fc7377ccbef3596ee385b51c432d60f1f3bcded262dca6a29b1e"
    ),
}


@pytest.mark.parametrize("family", list(PINNED), ids=lambda f: f.family)
def test_a_family_is_the_same_bytes_every_time(family):
    texts = "".join(text for _, text in generate(family, "test"))
    assert hashlib.sha256(texts.encode()).hexdigest() == PINNED[family]


def _grid(text: str) -> list[list[str]]:
    return [list(row) for row in text.splitlines()]


def _reach(text: str) -> bool:
    grid = _grid(text)
    start = next((r, c) for r, row in enumerate(grid) for c, x in enumerate(row) if x == "S")
    goal = next((r, c) for r, row in enumerate(grid) for c, x in enumerate(row) if x == "G")
    return goal in _distances(grid, start)


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(["perfect", "rooms", "open"]),
    st.integers(1, 12).map(lambda k: 2 * k + 1),
    st.integers(1, 12).map(lambda k: 2 * k + 1),
    st.integers(0, 2**32),
    st.sampled_from(["corner", "random"]),
    st.sampled_from(["corner", "far", "random"]),
)
def test_every_maze_made_has_a_path_from_start_to_goal(kind, width, height, seed, start, goal):
    family = Family(kind, width, height, count=2, seed=seed, rooms=1, holes=0.3, start=start, goal=goal)
    for name, text in generate(family, "test"):
        maze = parse_maze(text, name)
        assert (maze.width, maze.height) == (width, height) and _reach(text), text


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 10).map(lambda k: 2 * k + 1), st.integers(1, 10).map(lambda k: 2 * k + 1), st.integers(0, 999))
def test_a_perfect_maze_is_a_tree_with_one_path_between_any_two_cells(width, height, seed):
    """Its open cells and the moves between them form a tree: connected, with one move fewer than cells."""
    ((_, text),) = generate(Family("perfect", width, height, seed=seed), "test")
    grid = _grid(text)
    cells = [(r, c) for r, row in enumerate(grid) for c, x in enumerate(row) if x != "#"]
    moves = sum((r + 1, c) in set(cells) for r, c in cells) + sum((r, c + 1) in set(cells) for r, c in cells)
    assert moves == len(cells) - 1 and len(_distances(grid, cells[0])) == len(cells)


def test_generate_writes_the_files_a_config_runs_on(tmp_path):
    result = cli("maze", "generate", "perfect", "--size", "11x11", "--count", "3", "--out", tmp_path / "suite")
    assert result.exit_code == 0 and "3 perfect 11x11 from seed 0" in result.output, result.output
    made = {p.name: p.read_text() for p in (tmp_path / "suite").iterdir()}
    assert made == {f"{n}.txt": t for n, t in generate(Family("perfect", 11, 11, count=3), "test")}
    again = cli("maze", "generate", "perfect", "--size", "11x11", "--count", "3", "--out", tmp_path / "suite")
    assert again.exit_code == 0  # the same files again: nothing to refuse


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["perfect", "--size", "10x10"], ("needs odd sides", "try 11x11")),
        (["rooms", "--size", "11x11", "--rooms", "5"], ("5x5 rooms do not fit 11x11",)),
        (["open", "--size", "6x6", "--holes", "0.95"], ("no open 6x6 grid with holes 0.95", "1000 tries")),
        (["perfect", "--size", "eleven"], ("is not WIDTHxHEIGHT",)),
        (["perfect", "--size", "11x11", "--count", "0"], ("count", "from 1 to 10,000")),
        (["perfect", "--size", "11x11", "--goal", "middle"], ("goal 'middle' is not one of corner, far, random",)),
        (["perfect", "--size", "999x999", "--count", "10000"], ("9,980,010,000 cells", "at most 2,000,000")),
    ],
)
def test_a_family_that_cannot_be_made_is_one_line(tmp_path, args, words):
    result = cli("maze", "generate", *args, "--out", tmp_path / "out")
    assert names(refused(result), *words)
    assert not (tmp_path / "out").exists()


def test_a_file_with_other_text_is_refused_and_nothing_written(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "perfect-11x11-s0-1.txt").write_text("S.G\n")
    result = cli("maze", "generate", "perfect", "--size", "11x11", "--count", "2", "--out", tmp_path / "out")
    assert names(refused(result), "perfect-11x11-s0-1.txt", "already there with other text")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["perfect-11x11-s0-1.txt"]


SUITE = """\
name: suite
mazes:
  - {family: perfect, size: 7x7, count: 3, seed: 4}
  - %s/mazes/open5.txt
episodes: 20
max_steps: 50
methods:
  q-learning: {alpha: 0.5}
"""


def test_check_says_how_many_mazes_a_suite_makes_and_reads(tmp_path):
    from conftest import ROOT

    config = write(tmp_path / "s.yaml", SUITE % ROOT)
    result = cli("check", config)
    assert result.exit_code == 0, result.output
    assert "4 maze(s) x 1 method(s)" in result.output
    assert "perfect-7x7-s4-0 (" in result.output and "open5 (" in result.output
    many = write(tmp_path / "many.yaml", (SUITE % ROOT).replace("count: 3", "count: 10"))
    result = cli("check", many)
    assert result.exit_code == 0, result.output
    assert "11 mazes: 10 generated (10 perfect 7x7 from seed 4), 1 file" in result.output  # of what kind


@pytest.mark.parametrize(
    ("entry", "words"),
    [
        ("{family: perfect, size: 7x7, colour: red}", ("unknown key 'colour' in a maze family",)),
        ("{family: spiral, size: 7x7}", ("family 'spiral' is not one of perfect, rooms, open",)),
        ("{family: perfect}", ("a maze family needs family and size",)),
        ("{family: perfect, size: 7x7, extra: 2}", ("extra", "is not a number from 0 to 1")),
        ("nowhere/*.txt", ("'nowhere/*.txt' matches no maze file",)),
    ],
)
def test_a_bad_suite_entry_is_one_line(tmp_path, entry, words):
    config = write(tmp_path / "s.yaml", f"mazes: [{entry}]\nmethods: {{q-learning: {{}}}}\n")
    assert names(refused(cli("check", config)), f"{config}:1:", *words)  # where: the entry's line and column
