"""rich renderables: a maze, and a policy's arrows on it shaded by state value."""

from __future__ import annotations

import numpy as np
from rich.text import Text

from mwurl_cli.maze import CLIFF, GOAL, HOLE, START, WALL, Maze

_CELL_STYLE = {WALL: ("██", "grey50"), START: ("S ", "bold black on green"), GOAL: ("G ", "bold black on yellow"),
               HOLE: ("H ", "bold white on blue"), CLIFF: ("C ", "bold white on red"), ".": ("· ", "grey70")}
ARROWS = "↑→↓←"


def render_maze(maze: Maze) -> Text:
    """The maze, two characters per cell: walls as blocks, start, goals, holes and cliffs as coloured letters."""
    text = Text()
    for row in maze.rows:
        for ch in row:
            glyph, style = _CELL_STYLE[ch]
            text.append(glyph, style=style)
        text.append("\n")
    return text


def render_policy(maze: Maze, state_of_cell: np.ndarray, values: np.ndarray, policy: np.ndarray) -> Text:
    """Arrows of the most probable actions (ties shown as '+') on cells shaded from low (red) to high (green) value."""
    live = [values[s] for s in range(len(values))]
    lo, hi = float(np.min(live)), float(np.max(live))
    text = Text()
    for r, row in enumerate(maze.rows):
        for c, ch in enumerate(row):
            s = state_of_cell[r, c]
            if ch in (WALL, GOAL, HOLE, CLIFF):
                glyph, style = _CELL_STYLE[ch]
                text.append(glyph, style=style)
                continue
            best = np.flatnonzero(policy[s] >= policy[s].max() - 1e-12)
            glyph = ARROWS[best[0]] if len(best) == 1 else "+"
            frac = 0.5 if hi == lo else (values[s] - lo) / (hi - lo)
            red, green = int(200 * (1 - frac)) + 30, int(170 * frac) + 30
            text.append(f"{glyph} ", style=f"bold {'black' if ch != START else 'white'} on rgb({red},{green},60)")
        text.append("\n")
    return text
