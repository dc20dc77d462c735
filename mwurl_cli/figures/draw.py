"""Every figure of a comparison and of a sweep, from the plain data `analysis` computes, into files of one format
(png, pdf or svg). Only `mwurl compare` and `mwurl plot` import this package (matplotlib is not needed to run).

Per maze: <maze>-learning (return, exact value, success), <maze>-aggregates (interval estimates), <maze>-profile
(performance profile), <maze>-improvement (probability of improvement), <maze>-efficiency (sample efficiency),
<maze>-policies (final policies), and each method's own figures (<maze>-<label>-<suffix>). Per sweep: a sensitivity
figure per maze and parameter and a heatmap per method that varies two keys.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

from mwurl_cli.figures.aggregates import aggregates_figure, plot_efficiency, plot_improvement, plot_profile
from mwurl_cli.figures.learning import learning_figure
from mwurl_cli.figures.policies import policy_figure, policy_table_figure
from mwurl_cli.figures.style import COLUMN, RC, look, new_figure, save_figure, slug
from mwurl_cli.figures.sweep import heatmap_figure, sensitivity_figure

FORMATS = ("png", "pdf", "svg")


def draw_comparison(mazes: list[Any], folder: Path, fmt: str, seed_lines: int = 10) -> list[Path]:
    """Every figure of a comparison (see the module), one set per maze; returns the files written."""
    paths: list[Path] = []
    for m in mazes:
        single = [("profile", plot_profile), ("efficiency", plot_efficiency)]
        if m.improvement:
            single.insert(1, ("improvement", plot_improvement))
        figures: list[tuple[str, Callable[[], Any]]] = [
            ("learning", lambda m=m: learning_figure(m, seed_lines)),
            ("aggregates", lambda m=m: aggregates_figure(m)),
            *[(name, lambda m=m, fn=fn: _single(fn, m)) for name, fn in single],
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
    with matplotlib.rc_context(RC):
        fig = make()
        return [] if fig is None else [save_figure(fig, path)]


def _single(plot: Callable[..., Any], m: Any) -> Any:
    rows = max(1, len(m.improvement)) if plot is plot_improvement else 0
    fig = new_figure(COLUMN * (1 if rows else 1.45), 0.8 + 0.24 * rows if rows else 2.4)
    plot(m, ax=fig.subplots())
    return fig


def _own(m: Any, c: Any, spec: Any, table: dict[str, Any], params: dict[str, Any]) -> Any:
    """A method's own figure (its FigureSpec draws it), in the method's colour."""
    fig = new_figure(COLUMN * 1.3, 2.6)
    ax = fig.subplots()
    spec.draw(table, ax, look(c.label).colour, params)
    ax.set_title(f"{m.maze}, {c.label}: {spec.title} ({c.seeds} seeds)")
    return fig
