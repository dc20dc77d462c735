"""Maze families made from a seed, as ordinary maze text: the same family, size, parameters and seed give the same
bytes on every machine and every NumPy (the draws are PCG64's raw 64-bit outputs, which NumPy keeps stable, reduced
here by hand; `Generator` methods may change their streams between releases).

- `perfect`: a uniform spanning tree of the cells at even coordinates (Wilson's algorithm: loop-erased random
  walks), so exactly one path joins any two cells; `extra` opens that fraction of the remaining inner walls.
- `rooms`: k x k rooms (`rooms: k`) split by one-cell walls, joined by doorways along a spanning tree of the rooms
  (Wilson's again), `extra` the chance of a second doorway in every other shared wall.
- `open`: an open grid with each cell a hole with chance `holes` (FrozenLake's random maps), drawn again until a
  path joins start and goal.

Start and goal: `corner` (top left, bottom right; the goal top left where a random start took its corner), `far`
(the goal: the cell farthest from the start by moves), or `random` (distinct open cells). Every maze made is checked
to have a path from start to goal.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.model.maze import MAX_CELLS, parse_maze

FAMILIES = ("perfect", "rooms", "open")
PLACES = {"start": ("corner", "random"), "goal": ("corner", "far", "random")}
#: Tries of an open grid before the family says it cannot make one with a path.
TRIES = 1000


@dataclass(frozen=True)
class Family:
    """A family of mazes as a config or `mwurl maze generate` asks for it (see the module)."""

    family: str
    width: int
    height: int
    count: int = 1
    seed: int = 0
    extra: float = 0.0
    rooms: int = 2
    holes: float = 0.2
    start: str = "corner"
    goal: str = "corner"

    def names(self) -> list[str]:
        """The mazes' names (their files' stems): family, size, seed and index, e.g. perfect-11x11-s0-07."""
        digits = len(str(self.count - 1))
        return [f"{self.family}-{self.width}x{self.height}-s{self.seed}-{i:0{digits}d}" for i in range(self.count)]

    def describe(self) -> str:
        shown = {"perfect": ("extra",), "rooms": ("rooms", "extra"), "open": ("holes",)}[self.family]
        params = "".join(f", {k} {getattr(self, k):g}" for k in shown if getattr(self, k))
        return f"{self.count} {self.family} {self.width}x{self.height}{params} from seed {self.seed}"


def generate(f: Family, where: str) -> list[tuple[str, str]]:
    """Every maze of the family as (name, text); a family that cannot be made at its size is one MwurlError."""
    _check(f, where)
    made = []
    for i, name in enumerate(f.names()):
        draws = _Draws(np.random.SeedSequence([f.seed, i]))
        grid = {"perfect": _perfect, "rooms": _rooms, "open": _open}[f.family](f, draws, where)
        text = "\n".join("".join(row) for row in grid) + "\n"
        maze = parse_maze(text, f"{where}: {name}")  # every maze made has a path from start to goal: parse checks it
        assert maze.cells("G")
        made.append((name, text))
    return made


class _Draws:
    """Uniform draws from PCG64's raw outputs (stable across NumPy releases; see the module)."""

    def __init__(self, seed: np.random.SeedSequence):
        self.bits = np.random.PCG64(seed)

    def below(self, n: int) -> int:
        return int(self.bits.random_raw()) % n  # n is tiny against 2**64: the bias is below 1e-15

    def unit(self) -> float:
        return (int(self.bits.random_raw()) >> 11) * 2.0**-53


def _check(f: Family, where: str) -> None:
    if f.family not in FAMILIES:
        raise MwurlError(f"{where}: family {f.family!r} is not one of {', '.join(FAMILIES)}")
    if not (2 <= f.width and 2 <= f.height and f.width * f.height <= MAX_CELLS):
        raise MwurlError(f"{where}: size {f.width}x{f.height}: each side at least 2, at most {MAX_CELLS:,} cells")
    if f.family in ("perfect", "rooms") and (f.width % 2 == 0 or f.height % 2 == 0):
        raise MwurlError(
            f"{where}: a {f.family} maze needs odd sides (its cells and the walls between them alternate): "
            f"{f.width}x{f.height} cannot be made; try {f.width | 1}x{f.height | 1}"
        )
    if f.family == "rooms" and not _room_size(f):
        raise MwurlError(
            f"{where}: {f.rooms}x{f.rooms} rooms do not fit {f.width}x{f.height}: each side must be k rooms of the "
            f"same width and k-1 walls, e.g. {3 * f.rooms + f.rooms - 1}x{3 * f.rooms + f.rooms - 1}"
        )
    for key, allowed in PLACES.items():
        if getattr(f, key) not in allowed:
            raise MwurlError(f"{where}: {key} {getattr(f, key)!r} is not one of {', '.join(allowed)}")


def _room_size(f: Family) -> tuple[int, int] | None:
    k = f.rooms
    if k < 1 or (f.width - (k - 1)) % k or (f.height - (k - 1)) % k:
        return None
    w, h = (f.width - (k - 1)) // k, (f.height - (k - 1)) // k
    return (w, h) if w >= 1 and h >= 1 else None


def _tree(rows: int, cols: int, draws: _Draws) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """The edges of a uniform spanning tree of a rows x cols lattice (Wilson's algorithm)."""
    nodes = [(r, c) for r in range(rows) for c in range(cols)]
    in_tree = {nodes[draws.below(len(nodes))]}
    edges = []
    for node in nodes:
        step: dict[tuple[int, int], tuple[int, int]] = {}
        at = node
        while at not in in_tree:  # a random walk; a revisited cell's exit is overwritten: the loops erased
            near = [(at[0] + dr, at[1] + dc) for dr, dc in ((-1, 0), (0, 1), (1, 0), (0, -1))]
            near = [(r, c) for r, c in near if 0 <= r < rows and 0 <= c < cols]
            step[at] = near[draws.below(len(near))]
            at = step[at]
        at = node
        while at not in in_tree:
            in_tree.add(at)
            edges.append((at, step[at]))
            at = step[at]
    return edges


def _perfect(f: Family, draws: _Draws, where: str) -> list[list[str]]:
    grid = [["#"] * f.width for _ in range(f.height)]
    rows, cols = (f.height + 1) // 2, (f.width + 1) // 2
    for r in range(rows):
        for c in range(cols):
            grid[2 * r][2 * c] = "."
    for (r1, c1), (r2, c2) in _tree(rows, cols, draws):
        grid[r1 + r2][c1 + c2] = "."  # the wall between two cells, at the mean of their coordinates
    closed = [(r, c) for r in range(f.height) for c in range(f.width) if grid[r][c] == "#" and (r + c) % 2 == 1]
    for r, c in closed:  # a wall between two cells: one odd coordinate
        if f.extra and draws.unit() < f.extra:
            grid[r][c] = "."
    return _placed(grid, f, draws)


def _rooms(f: Family, draws: _Draws, where: str) -> list[list[str]]:
    w, h = _room_size(f) or (1, 1)
    k = f.rooms
    grid = [["#" if r % (h + 1) == h or c % (w + 1) == w else "." for c in range(f.width)] for r in range(f.height)]
    tree = {frozenset(e) for e in _tree(k, k, draws)}
    shared = [((r, c), (r, c + 1)) for r in range(k) for c in range(k - 1)]
    shared += [((r, c), (r + 1, c)) for r in range(k - 1) for c in range(k)]
    for a, b in shared:
        if frozenset((a, b)) in tree or (f.extra and draws.unit() < f.extra):
            if a[0] == b[0]:  # rooms side by side: a door in the wall column between them
                grid[a[0] * (h + 1) + draws.below(h)][a[1] * (w + 1) + w] = "."
            else:
                grid[a[0] * (h + 1) + h][a[1] * (w + 1) + draws.below(w)] = "."
    return _placed(grid, f, draws)


def _open(f: Family, draws: _Draws, where: str) -> list[list[str]]:
    for _ in range(TRIES):
        grid = _placed([["."] * f.width for _ in range(f.height)], f, draws)
        for r in range(f.height):
            for c in range(f.width):
                if grid[r][c] == "." and draws.unit() < f.holes:
                    grid[r][c] = "H"
        if _distances(grid, _find(grid, "S")).get(_find(grid, "G")) is not None:
            return grid
    raise MwurlError(
        f"{where}: no open {f.width}x{f.height} grid with holes {f.holes:g} had a path from start to goal in "
        f"{TRIES} tries; use fewer holes"
    )


def _placed(grid: list[list[str]], f: Family, draws: _Draws) -> list[list[str]]:
    """The start and goal put on open cells (see the module)."""
    free = [(r, c) for r in range(f.height) for c in range(f.width) if grid[r][c] == "."]
    start = (0, 0) if f.start == "corner" else free[draws.below(len(free))]
    grid[start[0]][start[1]] = "S"
    if f.goal == "corner":  # the bottom right corner, or the top left one where a random start took it
        goal = (f.height - 1, f.width - 1) if start != (f.height - 1, f.width - 1) else (0, 0)
    elif f.goal == "far":
        far = _distances(grid, start)
        goal = max(free, key=lambda cell: (far.get(cell, -1), -cell[0], -cell[1]))
    else:
        rest = [cell for cell in free if cell != start]
        goal = rest[draws.below(len(rest))]
    grid[goal[0]][goal[1]] = "G"
    return grid


def _find(grid: list[list[str]], ch: str) -> tuple[int, int]:
    return next((r, c) for r, row in enumerate(grid) for c, x in enumerate(row) if x == ch)


def _distances(grid: list[list[str]], start: tuple[int, int]) -> dict[tuple[int, int], int]:
    """Moves from `start` to every cell reachable through cells that are not walls or holes."""
    seen, queue = {start: 0}, deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in ((-1, 0), (0, 1), (1, 0), (0, -1)):
            n = (r + dr, c + dc)
            if 0 <= n[0] < len(grid) and 0 <= n[1] < len(grid[0]) and n not in seen and grid[n[0]][n[1]] not in "#H":
                seen[n] = seen[(r, c)] + 1
                queue.append(n)
    return seen
