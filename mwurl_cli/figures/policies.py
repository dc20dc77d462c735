"""Final policies of a maze: each method's arrows (its most probable action, length its probability) on its exact
state values, every panel on one colour scale with one colour bar, so that equal colours mean equal values; and,
for a model without a grid (Taxi), a table of its first states."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LinearSegmentedColormap, Normalize
from matplotlib.patches import Rectangle

from mwurl_cli.figures.style import PAGE, new_figure, place
from mwurl_cli.model.maze import CLIFF, END_CELLS, GOAL, HOLE, START, WALL, parse_maze

VALUE_MAP = LinearSegmentedColormap.from_list("value", ["#b2182b", "#f7f7f7", "#2166ac"])
#: action -> (dx, dy), y pointing up on the page
ARROW = {"up": (0, 1), "right": (1, 0), "down": (0, -1), "left": (-1, 0)}
MARK = {GOAL: "#1a9641", HOLE: "#2c7bb6", CLIFF: "#d7191c"}
#: States listed in the policy table of a model without a grid (policy-table.csv holds them all).
TABLE_ROWS = 40


def plot_policy(maze_text: str, policy: dict[str, np.ndarray], norm: Normalize, *, title: str, ax: Axes) -> Any:
    """One method's final policy on its exact state values (colours by `norm`); returns the image (for the bar)."""
    maze = parse_maze(maze_text)
    h, w = maze.height, maze.width
    values = np.full((h, w), np.nan)
    values[policy["row"], policy["col"]] = policy["value"]
    live = np.array([[maze.rows[r][c] not in (WALL, *END_CELLS) for c in range(w)] for r in range(h)])
    image = ax.imshow(np.where(live, values, np.nan), cmap=VALUE_MAP, norm=norm, extent=(-0.5, w - 0.5, h - 0.5, -0.5))
    for r, row in enumerate(maze.rows):
        for c, ch in enumerate(row):
            if ch == WALL:
                ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, color="#333333", lw=0))
            elif ch in END_CELLS:
                ax.text(c, r, ch, ha="center", va="center", fontsize=6, weight="bold", color=MARK[ch])
            elif ch == START:
                ax.text(c - 0.45, r - 0.45, "S", ha="left", va="top", fontsize=5, weight="bold")
    probs = np.stack([policy[k] for k in ARROW], axis=1)
    keep = live[policy["row"], policy["col"]]
    best = probs.argmax(axis=1)
    length = probs[np.arange(len(best)), best]
    dx = np.array([d[0] for d in ARROW.values()])[best] * length
    dy = np.array([d[1] for d in ARROW.values()])[best] * length
    x, y = policy["col"] - 0.38 * dx, policy["row"] + 0.38 * dy
    ax.quiver(x[keep], y[keep], dx[keep], -dy[keep], angles="xy", scale_units="xy", scale=1 / 0.76, width=0.006)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=7)
    return image


def policy_figure(m: Any) -> Any | None:
    """Every method's final policy of the maze, on one colour scale; None where there is none to draw."""
    shown = [c for c in m.curves if c.policy is not None]
    if not shown or not m.maze_text:
        return None
    cols = min(3, len(shown))
    rows = -(-len(shown) // cols)
    maze = parse_maze(m.maze_text)
    width = PAGE
    height = min(9.0, rows * (width / cols) * maze.height / maze.width + 0.5)
    fig = new_figure(width, height)
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax in axes[len(shown) :]:
        ax.set_axis_off()
    lo, hi = m.value_range
    norm = Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1)
    image = None
    for ax, c in zip(axes, shown, strict=False):
        image = plot_policy(m.maze_text, c.policy, norm, title=f"{c.label} (seed {c.policy_seed})", ax=ax)
    place(fig, left=0.1, right=0.95, top=0.25, bottom=0.1, wgap=0.15, hgap=0.3)
    h = fig.get_size_inches()[1]
    cax = fig.add_axes((1 - 0.72 / width, 0.1 / h, 0.12 / width, 1 - 0.35 / h))
    fig.colorbar(image, cax=cax, label="exact state value")
    return fig


def policy_table_figure(m: Any) -> Any | None:
    """A model without a grid (Taxi): its first states, each with every method's exact value and chosen action."""
    shown = [c for c in m.curves if c.table is not None]
    if not shown:
        return None
    first = shown[0].table
    n = min(TABLE_ROWS, len(first["state"]))
    cells = [
        [str(first["label"][i])]
        + [f"{c.table['value'][i]:.4g}  {c.table['action'][i]} ({c.table['probability'][i]:.2f})" for c in shown]
        for i in range(n)
    ]
    fig = new_figure(min(PAGE * 1.6, 2.6 + 1.6 * len(shown)), 0.6 + 0.16 * n)
    ax = fig.subplots()
    place(fig, left=0.05, right=0.05, top=0.4, bottom=0.05)
    ax.set_axis_off()
    header = ["state"] + [f"{c.label} (seed {c.policy_seed})" for c in shown]
    table = ax.table(cellText=cells, colLabels=header, loc="upper center", cellLoc="left", colLoc="left")
    table.auto_set_font_size(False)
    table.set_fontsize(6)
    table.auto_set_column_width(list(range(len(header))))
    return fig
