"""Every figure of a comparison and of a sweep, from the plain data `analysis` computes, into files of one format
(png, pdf or svg). Only `mwurl compare` and `mwurl plot` import this package (matplotlib is not needed to run).

Per maze: <maze>-learning (return, exact value, success), <maze>-aggregates (interval estimates), <maze>-reliability
(performance profile, probability of improvement, sample efficiency), <maze>-policies (final policies), and each
method's own figures (<maze>-<label>-<suffix>). Per sweep: a sensitivity
figure per maze and parameter and a heatmap per method that varies two keys.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

from mwurl_cli.figures.aggregates import aggregates_figure, reliability_figure
from mwurl_cli.figures.learning import learning_figure
from mwurl_cli.figures.policies import policy_figure, policy_table_figure
from mwurl_cli.figures.style import (
    COLUMN,
    LINE,
    RC,
    VECTOR,
    count_axis,
    look,
    new_figure,
    place,
    save_figure,
    slug,
    wrapped,
)
from mwurl_cli.figures.sweep import heatmap_figure, sensitivity_figure

FORMATS = ("png", "pdf", "svg")


def draw_comparison(mazes: list[Any], folder: Path, fmt: str, seed_lines: int = 10) -> list[Path]:
    """Every figure of a comparison (see the module), one set per maze; returns the files written."""
    paths: list[Path] = []
    for m in mazes:
        figures: list[tuple[str, Callable[[], Any]]] = [
            ("learning", lambda m=m: learning_figure(m, seed_lines)),
            ("aggregates", lambda m=m: aggregates_figure(m)),
            ("reliability", lambda m=m: reliability_figure(m) if len(m.curves) > 1 else None),  # compares methods
            ("policies", lambda m=m: policy_figure(m) or policy_table_figure(m)),
        ]
        for name, make in figures:
            paths += _saved(make, folder / f"{m.maze}-{name}.{fmt}")
        for c in m.curves:
            for own in c.figures:
                path = folder / f"{m.maze}-{slug(c.label)}-{own[0].suffix}.{fmt}"
                paths += _saved(lambda m=m, c=c, own=own: _own(m, c, *own), path)
    return paths


def draw_sweep(panels: list[Any], heats: list[Any], folder: Path, fmt: str) -> list[Path]:
    """A sweep's figures: a sensitivity figure per maze and parameter, a heatmap per method that varies two keys."""
    paths: list[Path] = []
    for panel in panels:
        paths += _saved(lambda p=panel: sensitivity_figure(p), folder / f"{panel.maze}-sweep-{slug(panel.name)}.{fmt}")
    for heat in heats:
        paths += _saved(lambda h=heat: heatmap_figure(h), folder / f"{heat.maze}-{slug(heat.method)}-heatmap.{fmt}")
    return paths


def _saved(make: Callable[[], Any], path: Path) -> list[Path]:
    """Make a figure under the paper style and save it; nothing when there is nothing to draw."""
    VECTOR["on"] = path.suffix != ".png"
    with matplotlib.rc_context(RC):
        fig = make()
        return [] if fig is None else [save_figure(fig, path)]


def _own(m: Any, c: Any, spec: Any, table: dict[str, Any], params: dict[str, Any]) -> Any:
    """A method's own figure (its FigureSpec draws it), in the method's colour."""
    fig = new_figure(COLUMN * 1.45, 2.7)
    ax = fig.subplots()
    spec.draw(table, ax, look(c.label).colour, params)
    count_axis(ax)  # a method's own figures are drawn against its episodes or rounds
    ax.set_title(wrapped(f"{m.maze}, {c.label}: {spec.title} ({c.seeds} seeds)", COLUMN * 1.45))
    rows = _legend_below(fig)
    fig.set_size_inches(COLUMN * 1.45, 2.7 + LINE * rows)
    place(fig, top=0.5, bottom=0.42 + LINE * rows + (0.08 if rows else 0), right=0.65 if len(fig.axes) > 1 else 0.15)
    return fig


def _legend_below(fig: Any) -> int:
    """Gather the legends a method drew inside its panels into one below them (a legend inside hides lines);
    returns its rows."""
    handles, labels = [], []
    for ax in fig.axes:
        if (legend := ax.get_legend()) is not None:
            handles += legend.legend_handles
            labels += [text.get_text() for text in legend.get_texts()]
            legend.remove()
    if not labels:
        return 0
    cols = 1 if max(map(len, labels)) > 30 else min(3, len(labels))
    fig.legend(handles, labels, loc="lower center", ncols=cols, bbox_to_anchor=(0.5, 0.0), fontsize=6)
    return -(-len(labels) // cols)
