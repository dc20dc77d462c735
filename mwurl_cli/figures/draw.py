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
from mwurl_cli.figures.tables import (
    aggregates_table,
    csv_text,
    heatmap_table,
    learning_table,
    reliability_table,
    rows_table,
    sensitivity_table,
)
from mwurl_cli.files import write_atomic

FORMATS = ("png", "pdf", "svg")
#: A figure's numbers: a header and its rows (see figures.tables).
Table = tuple[tuple[str, ...], list[tuple]]


def draw_comparison(mazes: list[Any], folder: Path, fmt: str, seed_lines: int = 10) -> list[Path]:
    """Every figure of a comparison (see the module), one set per maze; returns the files written."""
    paths: list[Path] = []
    for m in mazes:
        figures: list[tuple[str, Callable[[], Any], Callable[[], Table]]] = [
            ("learning", lambda m=m: learning_figure(m, seed_lines), lambda m=m: learning_table(m)),
            ("aggregates", lambda m=m: aggregates_figure(m), lambda m=m: aggregates_table(m)),
            # the reliability figure compares methods: none for one alone
            (
                "reliability",
                lambda m=m: reliability_figure(m) if len(m.curves) > 1 else None,
                lambda m=m: reliability_table(m),
            ),
            ("policies", lambda m=m: policy_figure(m) or policy_table_figure(m), lambda m=m: _policies_table(m)),
        ]
        for name, make, table in figures:
            paths += _saved(make, folder / f"{m.maze}-{name}.{fmt}", table)
        for c in m.curves:
            for own in c.figures:
                path = folder / f"{m.maze}-{slug(c.label)}-{own[0].suffix}.{fmt}"
                paths += _saved(
                    lambda m=m, c=c, own=own: _own(m, c, *own), path, lambda c=c, own=own: rows_table(c.label, own[1])
                )
    return paths


def _policies_table(m: Any) -> Table:
    """The final policies drawn: each method's rows of its first seed (policies.csv's, or the policy table's)."""
    header: tuple[str, ...] = ()
    rows: list[tuple] = []
    for c in m.curves:
        drawn = c.policy if c.policy is not None and m.maze_text else c.table
        if drawn is not None:
            header, more = rows_table(c.label, drawn)
            rows += more
    return header, rows


def draw_sweep(panels: list[Any], heats: list[Any], folder: Path, fmt: str) -> list[Path]:
    """A sweep's figures: a sensitivity figure per maze and parameter, a heatmap per method that varies two keys."""
    paths: list[Path] = []
    for panel in panels:
        path = folder / f"{panel.maze}-sweep-{slug(panel.name)}.{fmt}"
        paths += _saved(lambda p=panel: sensitivity_figure(p), path, lambda p=panel: sensitivity_table(p))
    for heat in heats:
        path = folder / f"{heat.maze}-{slug(heat.method)}-heatmap.{fmt}"
        paths += _saved(lambda h=heat: heatmap_figure(h), path, lambda h=heat: heatmap_table(h))
    return paths


def _saved(make: Callable[[], Any], path: Path, table: Callable[[], Table]) -> list[Path]:
    """Make a figure under the paper style and save it, with the numbers it draws beside it (NAME.csv); nothing
    when there is nothing to draw."""
    VECTOR["on"] = path.suffix != ".png"
    with matplotlib.rc_context(RC):
        fig = make()
        if fig is None:
            return []
        saved = save_figure(fig, path)
    write_atomic(path.with_suffix(".csv"), csv_text(*table()))
    return [saved]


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
