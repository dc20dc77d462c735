"""rich renderables: a maze, and a policy's arrows on it shaded by state value."""

from __future__ import annotations

import numpy as np
from rich.text import Text

from mwurl_cli.model.maze import CLIFF, END_CELLS, GOAL, HOLE, START, WALL, Maze
from mwurl_cli.model.mdp import EVENT_BUMP, EVENT_CLIFF, EVENT_GOAL, EVENT_HOLE, landed

_CELL_STYLE = {
    WALL: ("██", "grey50"),
    START: ("S ", "bold black on green"),
    GOAL: ("G ", "bold black on yellow"),
    HOLE: ("H ", "bold white on blue"),
    CLIFF: ("C ", "bold white on red"),
    ".": ("· ", "grey70"),
}
#: The glyph of each action of a grid (the four moves, the king's moves and "stay").
ARROWS = {
    "up": "↑",
    "right": "→",
    "down": "↓",
    "left": "←",
    "up-right": "↗",
    "down-right": "↘",
    "down-left": "↙",
    "up-left": "↖",
    "stay": "○",
}


def render_maze(maze: Maze) -> Text:
    """The maze, two characters per cell: walls as blocks, start, goals, holes and cliffs as coloured letters."""
    text = Text()
    for row in maze.rows:
        for ch in row:
            glyph, style = _CELL_STYLE[ch]
            text.append(glyph, style=style)
        text.append("\n")
    return text


def render_policy(mdp, values: np.ndarray, policy: np.ndarray) -> Text:
    """Arrows of the most probable actions (ties shown as '+') on cells shaded from low (red) to high (green) value;
    a model without a grid as a table (`render_table`)."""
    if mdp.maze is None or not set(mdp.actions) <= set(ARROWS):
        return render_table(mdp, values, policy)
    arrows = [ARROWS[name] for name in mdp.actions]
    lo, hi = float(np.min(values)), float(np.max(values))
    text = Text()
    for r, row in enumerate(mdp.maze.rows):
        for c, ch in enumerate(row):
            s = mdp.state_of_cell[r, c]
            if ch in (WALL, *END_CELLS) or s < 0:
                glyph, style = _CELL_STYLE[ch]
                text.append(glyph, style=style)
                continue
            best = np.flatnonzero(policy[s] >= policy[s].max() - 1e-12)
            glyph = arrows[best[0]] if len(best) == 1 else "+"
            frac = 0.5 if hi == lo else (values[s] - lo) / (hi - lo)
            red, green = int(200 * (1 - frac)) + 30, int(170 * frac) + 30
            text.append(f"{glyph} ", style=f"bold {'black' if ch != START else 'white'} on rgb({red},{green},60)")
        text.append("\n")
    return text


#: Characters per cell of a grid of values.
VALUE_WIDTH = 7


def render_values(mdp, values: np.ndarray, width: int = VALUE_WIDTH) -> Text:
    """Each cell's value as a number (3 significant digits), walls blank, terminal cells by their letter."""
    text = Text()
    for r, row in enumerate(mdp.maze.rows):
        for c, ch in enumerate(row):
            s = mdp.state_of_cell[r, c]
            if ch == WALL or s < 0:
                text.append(" " * width)
            elif ch in END_CELLS:
                text.append(f"{ch:>{width - 1}} ", style=_CELL_STYLE[ch][1])
            else:
                text.append(f"{values[s]:>{width - 1}.3g} ")
        text.append("\n")
    return text


def episode_facts(mdp, trace: np.ndarray) -> dict[str, int]:
    """Counts of what an episode did, from its rows (state, action, outcome): steps, bumps, holes, cliff falls, goal."""
    events = mdp.event[trace[:, 0], trace[:, 1], trace[:, 2]] if len(trace) else np.zeros(0, dtype=np.int8)
    return {
        "steps": len(trace),
        "bumps": int((events == EVENT_BUMP).sum()),
        "holes": int((events == EVENT_HOLE).sum()),
        "cliff_falls": int((events == EVENT_CLIFF).sum()),
        "goal": int((events == EVENT_GOAL).any()),
    }


def render_episode(mdp, trace: np.ndarray, width: int) -> Text:
    """The maze with one episode's path: the last action taken in each visited cell as an arrow, '!' after a cell
    where the agent bumped into a wall, entered holes and cliff cells struck through in red, a reached goal in green.
    One character per cell when two would not fit in `width` columns. A model that is no maze file (a Gymnasium
    environment) is shown as its path, state by state."""
    if mdp.source is not None:
        return render_path(mdp, trace)
    maze = mdp.maze
    compact = 2 * maze.width > width
    arrows: dict[tuple[int, int], int] = {}
    bumped, entered = set(), set()
    for s, a, j in trace:
        cell = tuple(mdp.cells[s])
        arrows[cell] = int(a)
        event = mdp.event[s, a, j]
        if event == EVENT_BUMP:
            bumped.add(cell)
        elif event in (EVENT_HOLE, EVENT_CLIFF, EVENT_GOAL):
            entered.add(landed(mdp, int(s), int(a), int(j)))
    text = Text()
    for r, row in enumerate(maze.rows):
        for c, ch in enumerate(row):
            if ch == WALL:
                text.append("█" if compact else "██", style="grey50")
            elif ch in END_CELLS and (r, c) in entered:
                text.append(
                    ch if compact else ch + "*", style="bold white on green" if ch == GOAL else "bold white on red"
                )
            elif ch in END_CELLS:
                glyph, style = _CELL_STYLE[ch]
                text.append(glyph[0] if compact else glyph, style=style)
            elif (r, c) in arrows:
                mark = ARROWS.get(mdp.actions[arrows[(r, c)]], "?")
                style = "bold black on green" if ch == START else "bold cyan"
                text.append(mark if compact else mark + ("!" if (r, c) in bumped else " "), style=style)
            else:
                glyph, style = _CELL_STYLE[ch]
                text.append(glyph[0] if compact else glyph, style=style)
        text.append("\n")
    return text


#: Steps of a path shown in full; a longer one shows its first and last PATH_SHOWN // 2.
PATH_SHOWN = 24


def render_path(mdp, trace: np.ndarray) -> Text:
    """An episode as its steps: state, action and where it led (an end in green or red)."""
    text = Text()
    rows = list(range(len(trace)))
    if len(rows) > PATH_SHOWN:
        rows = rows[: PATH_SHOWN // 2] + [-1] + rows[-PATH_SHOWN // 2 :]
    for i in rows:
        if i < 0:
            text.append(f"  ... {len(trace) - PATH_SHOWN} more steps ...\n", style="grey50")
            continue
        s, a, j = (int(x) for x in trace[i])
        nxt, event = int(mdp.next_state[s, a, j]), mdp.event[s, a, j]
        text.append(f"  {i + 1:>4}  {mdp.label(s)}  ", style="grey70")
        text.append(mdp.actions[a], style="bold cyan")
        style = {EVENT_GOAL: "bold white on green", EVENT_HOLE: "bold white on red"}.get(int(event), "")
        text.append(f"  -> {mdp.label(nxt)}\n", style=style)
    return text


def render_table(mdp, values: np.ndarray, policy: np.ndarray, limit: int = 60) -> Text:
    """A model without a grid: each state's value and best actions (several where they tie), the first `limit`."""
    text = Text()
    for s in range(min(limit, mdp.n_states)):
        if mdp.terminal[s]:
            continue
        best = np.flatnonzero(policy[s] >= policy[s].max() - 1e-12)
        text.append(f"  {mdp.label(s):<44} {values[s]:>10.4g}  ")
        text.append(" | ".join(mdp.actions[a] for a in best) + "\n", style="bold cyan")
    if mdp.n_states > limit:
        text.append(f"  ... and {mdp.n_states - limit} more states\n", style="grey50")
    return text


def render_weights(weights: dict[str, float], width: int = 30) -> Text:
    """Each strategy's normalized weight as a bar."""
    text = Text()
    name_width = max(len(n) for n in weights)
    for name, w in weights.items():
        filled = int(round(w * width))
        text.append(f"  {name:<{name_width}} ")
        text.append("█" * filled, style="bold magenta")
        text.append("░" * (width - filled), style="grey50")
        text.append(f" {w:.3f}\n")
    return text
