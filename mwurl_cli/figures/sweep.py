"""A sweep's figures: performance against one parameter in the manner of Sutton & Barto's Figure 6.3 (`Panel` of
`analysis.study`), and a method's asymptotic value over the grid of its two swept keys (`Heat`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter, ScalarFormatter

from mwurl_cli.figures.policies import VALUE_MAP
from mwurl_cli.figures.style import COLUMN, label_room, look, new_figure, place, wrapped

#: The two measures of a sensitivity figure and how each is drawn.
MEASURES = (("value", "-", "asymptotic: at the end"), ("interim", (0, (4, 2)), "interim: over the first 10%"))


def plot_sensitivity(panel: Any, *, ax: Axes | None = None) -> Axes:
    """Per method, the exact value of the deployed policy at the end (solid) and over the first 10% of training
    (dashed) against the parameter, each with its interval; ticks at the swept values, on a log axis where the
    sweep is."""
    ax = ax if ax is not None else new_figure(COLUMN * 1.35, 2.8).subplots()
    swept: set[float] = set()
    for line in panel.lines:
        colour = look(line.method).colour
        x = np.array(line.x, dtype=float) if panel.numeric else np.arange(len(line.x))
        swept |= set(x.tolist())
        for measure, style, _ in MEASURES:
            mean, lo, hi = line.y[measure]
            ax.plot(x, mean, color=colour, ls="none" if panel.random else style, marker="o", ms=3)
            if np.isfinite(lo).all():
                if panel.random:
                    ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], fmt="none", ecolor=colour, alpha=0.5)
                else:
                    ax.fill_between(x, lo, hi, color=colour, alpha=0.14 if style == "-" else 0.07, lw=0)
        if not panel.numeric:
            ax.set_xticks(np.arange(len(line.x)), [str(v) for v in line.x])
    if panel.log:
        ax.set_xscale("log")
    if panel.numeric and not panel.random and len(swept) <= 12:
        ax.set_xticks(sorted(swept), [f"{v:g}" for v in sorted(swept)])
        ax.xaxis.set_minor_formatter(NullFormatter())
    elif panel.numeric:
        ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.set(xlabel=panel.name, ylabel="exact value of the deployed policy")
    ax.set_title(f"{panel.maze}: sensitivity to {panel.name}; {panel.seeds} tuning seeds a point")
    ax.grid(True)
    ax.legend(handles=_legend(panel), fontsize=6, loc="best")
    return ax


def _legend(panel: Any) -> list[Line2D]:
    """One entry per method (its colour, with the keys it is averaged over) and one per measure (its line style)."""
    handles = []
    for line in panel.lines:
        over = f" (mean over {', '.join(k.split('.')[-1] for k in line.marginal)})" if line.marginal else ""
        handles.append(Line2D([], [], color=look(line.method).colour, lw=4, label=line.method + over))
    for _, style, what in MEASURES:
        handles.append(Line2D([], [], color="0.3", ls=style, label=what))
    return handles


def sensitivity_figure(panel: Any) -> Any:
    fig = new_figure(COLUMN * 1.6, 3.0)
    ax = fig.subplots()
    plot_sensitivity(panel, ax=ax)
    ax.set_title(wrapped(ax.get_title(), COLUMN * 1.6))
    place(fig, top=0.55, left=max(0.6, label_room(ax) + 0.08))
    return fig


def plot_heatmap(heat: Any, *, ax: Axes | None = None) -> tuple[Axes, Any]:
    """The asymptotic exact value of one method over the grid of its two swept keys, each cell labelled."""
    ax = ax if ax is not None else new_figure(COLUMN, 2.6).subplots()
    image = ax.imshow(heat.z, cmap=VALUE_MAP, origin="lower", aspect="auto")
    ax.set_xticks(np.arange(len(heat.x)), [str(v) for v in heat.x])
    ax.set_yticks(np.arange(len(heat.y)), [str(v) for v in heat.y])
    for (r, c), v in np.ndenumerate(heat.z):
        if np.isfinite(v):
            ax.text(c, r, f"{v:.3g}", ha="center", va="center", fontsize=6)
    ax.set(xlabel=heat.keys[0], ylabel=heat.keys[1])
    width = ax.figure.get_size_inches()[0]
    ax.set_title(
        wrapped(f"{heat.maze}, {heat.method}: exact value at the end, mean over {heat.seeds} tuning seeds", width)
    )
    return ax, image


def heatmap_figure(heat: Any) -> Any:
    width, height = max(COLUMN, min(7.0, 1.6 + 0.7 * len(heat.x))), 1.6 + 0.4 * len(heat.y)
    fig = new_figure(width, height)
    _, image = plot_heatmap(heat, ax=fig.subplots())
    place(fig, left=0.7, right=1.0, top=0.5, bottom=0.5)
    cax = fig.add_axes((1 - 0.8 / width, 0.5 / height, 0.12 / width, 1 - 1.0 / height))
    fig.colorbar(image, cax=cax, label="exact value")
    return fig
