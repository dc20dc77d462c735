"""Maze text files -> `Maze`: cells, start, goals, holes and cliffs, with file:line:col in every error."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from pathlib import Path

from mwurl_cli.errors import MwurlError

WALL, FREE, START, GOAL, HOLE, CLIFF = "#", ".", "S", "G", "H", "C"
ALPHABET = "#.FSGHC"
#: Cells no episode stays in: entering a goal or a hole ends it, entering a cliff sends the agent back to the start
#: (or ends it, with ``cliff: terminate``). Their states are terminal in the model; renderers mark them.
END_CELLS = (GOAL, HOLE, CLIFF)
#: Actions 0..3 and their (row, column) moves.
ACTIONS = ("up", "right", "down", "left")
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))
#: King's moves (Sutton & Barto, Exercise 6.9): the eight compass moves clockwise from up; "stay" is a ninth.
KING_ACTIONS = ("up", "up-right", "right", "down-right", "down", "down-left", "left", "up-left")
KING_MOVES = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
STAY = "stay"
#: Largest maze accepted, in cells; far beyond what tabular methods learn in reasonable time.
MAX_CELLS = 1_000_000


@dataclass(frozen=True)
class Maze:
    """A rectangular grid of cells; ``rows[r][c]`` is one of ``# . S G H C`` (``F`` is read as ``.``)."""

    name: str
    rows: tuple[str, ...]
    start: tuple[int, int]

    @property
    def height(self) -> int:
        return len(self.rows)

    @property
    def width(self) -> int:
        return len(self.rows[0])

    def cell(self, r: int, c: int) -> str:
        """The cell at (r, c); outside the grid counts as wall."""
        if 0 <= r < self.height and 0 <= c < self.width:
            return self.rows[r][c]
        return WALL

    def cells(self, kind: str) -> list[tuple[int, int]]:
        """All (row, column) positions holding ``kind``, in row-major order."""
        return [(r, c) for r, row in enumerate(self.rows) for c, ch in enumerate(row) if ch == kind]


def parse_maze(text: str, source: str = "<maze>") -> Maze:
    """Parse maze text; every problem raises MwurlError naming ``source:line:col``."""
    lines = text.split("\n")
    while lines and lines[-1].strip() == "":
        lines.pop()
    if not any(line.strip() for line in lines):
        raise MwurlError(f"{source}: the maze file is empty; write the grid with one row per line ({ALPHABET})")
    rows: list[str] = []
    starts: list[tuple[int, int]] = []
    for i, raw in enumerate(lines):
        line = raw.rstrip("\r").rstrip(" ")
        if line == "" and not rows:
            continue  # blank lines before the grid
        if line == "":
            raise MwurlError(f"{source}:{i + 1}:1: empty row inside the maze; every row must hold {len(rows[0])} cells")
        for j, ch in enumerate(line):
            if ch not in ALPHABET:
                shown = "a tab" if ch == "\t" else f"unknown cell {ch!r}"
                raise MwurlError(f"{source}:{i + 1}:{j + 1}: {shown}; expected one of {' '.join(ALPHABET)}")
            if ch == START:
                starts.append((len(rows), j, i + 1))
        if rows and len(line) != len(rows[0]):
            raise MwurlError(
                f"{source}:{i + 1}:{min(len(line), len(rows[0])) + 1}: ragged row of {len(line)} cells; "
                f"row 1 has {len(rows[0])} and every row must have the same width"
            )
        rows.append(line.replace("F", FREE))
    if len(rows) * len(rows[0]) > MAX_CELLS:
        raise MwurlError(f"{source}:1:1: maze of {len(rows)}x{len(rows[0])} cells is larger than {MAX_CELLS:,} cells")
    if not starts:
        raise MwurlError(f"{source}:1:1: no start cell 'S'; mark exactly one")
    if len(starts) > 1:
        (_, c0, line0), (_, c, line) = starts[:2]
        raise MwurlError(
            f"{source}:{line}:{c + 1}: a second start cell 'S' (the first is at {line0}:{c0 + 1}); mark exactly one"
        )
    maze = Maze(name=Path(source).stem, rows=tuple(rows), start=starts[0][:2])
    goals = maze.cells(GOAL)
    if not goals:
        raise MwurlError(f"{source}:1:1: no goal cell 'G'; mark at least one")
    if not _goal_reachable(maze):
        _, c, line = starts[0]
        raise MwurlError(
            f"{source}:{line}:{c + 1}: no goal is reachable from the start without crossing a wall, hole or cliff"
        )
    return maze


def load_maze(path: str | Path) -> Maze:
    """Read and parse a maze file; a missing, unreadable or non-text file raises MwurlError."""
    return parse_maze(maze_text(path), str(path))


def maze_text(path: str | Path) -> str:
    """A maze file's text; a missing, unreadable or non-text file raises MwurlError."""
    p = Path(path)
    if not p.exists():
        raise MwurlError(f"{p}: no such maze file")
    if p.is_dir():
        raise MwurlError(f"{p}: is a directory, not a maze file")
    data = p.read_bytes()
    if b"\0" in data:
        raise MwurlError(f"{p}: is a binary file, not a maze text file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise MwurlError(f"{p}:{line}:{col}: not UTF-8 text (byte 0x{data[e.start]:02x})") from None
    return text.removeprefix("\ufeff")


def _goal_reachable(maze: Maze) -> bool:
    """Whether some goal is reachable from the start by moves through free cells (breadth-first search)."""
    seen = {maze.start}
    queue = deque([maze.start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in MOVES:
            nxt = (r + dr, c + dc)
            ch = maze.cell(*nxt)
            if ch == GOAL:
                return True
            if ch in (FREE, START) and nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return False
