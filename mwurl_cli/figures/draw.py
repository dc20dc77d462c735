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
from mwurl_cli.figures.jobs import Job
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


def draw_job(job: Job, folder: Path, fmt: str) -> Path:
    """Draw one figure under the paper style into folder/STEM.FMT, with the numbers it draws beside it
    (STEM.csv); returns the file."""
    make, table = KINDS[job.kind]
    path = folder / f"{job.stem}.{fmt}"
    VECTOR["on"] = fmt != "png"
    with matplotlib.rc_context(RC):
        saved = save_figure(make(job.data), path)
    write_atomic(path.with_suffix(".csv"), csv_text(*table(job.data)))
    return saved


def _policies(m: Any) -> Any:
    return policy_figure(m) or policy_table_figure(m)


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


def _own(data: tuple) -> Any:
    """A method's own figure (its FigureSpec draws it), in the method's colour."""
    maze, label, seeds, spec, table, params = data
    fig = new_figure(COLUMN * 1.45, 2.7)
    ax = fig.subplots()
    spec.draw(table, ax, look(label).colour, params)
    count_axis(ax)  # a method's own figures are drawn against its episodes or rounds
    ax.set_title(wrapped(f"{maze}, {label}: {spec.title}", COLUMN * 1.45))
    rows = _legend_below(fig)
    fig.set_size_inches(COLUMN * 1.45, 2.7 + LINE * rows)
    place(fig, top=0.35, bottom=0.42 + LINE * rows + (0.08 if rows else 0), right=0.65 if len(fig.axes) > 1 else 0.15)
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


def _own_table(data: tuple) -> Table:
    return rows_table(data[1], data[4])


#: Each kind of figure: what draws it and what table its numbers are written as.
KINDS: dict[str, tuple[Callable[[Any], Any], Callable[[Any], Table]]] = {
    "learning": (learning_figure, learning_table),
    "aggregates": (aggregates_figure, aggregates_table),
    "reliability": (reliability_figure, reliability_table),
    "policies": (_policies, _policies_table),
    "own": (_own, _own_table),
    "sensitivity": (sensitivity_figure, sensitivity_table),
    "heatmap": (heatmap_figure, heatmap_table),
}
