"""rliable's views of a maze (Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice"), on the final
exact value of each method's deployed policy over its seeds: interval estimates of the median, IQM and mean and of
the exact optimality gap; the performance profile; the probability of improvement of the best method over each
other; the sample-efficiency curve. Each `plot_*` draws on the Axes given (or new ones) and returns them."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes

from mwurl_cli.figures.learning import legend_below, method_lines
from mwurl_cli.figures.style import (
    CHAR,
    COLUMN,
    LINE,
    OPTIMAL,
    PAGE,
    count_axis,
    look,
    new_figure,
    place,
    place_row,
    wrapped,
)

METRICS = ("Median", "IQM", "Mean", "Optimality gap")


def plot_interval_estimates(curves: list[Any], axes: list[Axes], what: str = "exact value") -> list[Axes]:
    """One panel per metric: each method's point estimate (a tick) and 95% interval (a bar), one row per method;
    `what` the scores are (the exact value on one maze, the normalized score across a suite)."""
    labels = [c.label for c in curves]
    across = what != "exact value"
    for ax, metric in zip(axes, METRICS, strict=True):
        for i, c in enumerate(curves):
            e, style = c.estimates[metric], look(c.label)
            if np.isfinite(e.lo):
                ax.barh(i, e.hi - e.lo, left=e.lo, height=0.6, color=style.colour, alpha=0.75, lw=0)
            ax.plot([e.point, e.point], [i - 0.35, i + 0.35], color="black", lw=1.2, solid_capstyle="butt")
        ax.set_yticks(range(len(labels)), labels if ax is axes[0] else [])
        ax.set_ylim(len(labels) - 0.5, -0.5)
        ax.set_xlabel(
            ("optimality gap" if across else "exact optimality gap") if metric == "Optimality gap" else f"final {what}"
        )
        # per maze, the median over seeds; rliable's median is over tasks of per-task means (one maze: the mean)
        ax.set_title("Median of seeds" if metric == "Median" and not across else metric)
        ax.grid(True, axis="x")
        ends = [v for c in curves for e in [c.estimates[metric]] for v in (e.point, e.lo, e.hi) if np.isfinite(v)]
        lo, hi = min(ends), max(ends)
        pad = 0.06 * (hi - lo) if hi > lo else max(1.0, 0.06 * abs(hi))
        ax.set_xlim(lo - pad, hi + pad)  # no estimate on the frame (bars pin matplotlib's margins to their edges)
    return axes


def aggregates_figure(m: Any) -> Any:
    """The interval estimates of every method, four metrics side by side, the method names at the left."""
    names = max(len(c.label) for c in m.curves)
    fig = new_figure(PAGE, 0.95 + 0.22 * len(m.curves))
    axes = list(fig.subplots(1, 4))
    plot_interval_estimates(m.curves, axes, getattr(m, "what", "exact value"))
    place(fig, left=0.15 + CHAR * names, right=0.2, top=0.32, bottom=0.42, wgap=0.25)  # room for a last tick
    return fig


def plot_profile(m: Any, *, ax: Axes | None = None) -> Axes:
    """The fraction of seeds whose final exact value is above tau, for every tau, with its band."""
    ax = ax if ax is not None else new_figure(COLUMN, 2.4).subplots()
    _, bands = m.profile
    method_lines(ax, m.curves, lambda c: bands[c.label], steps=True)
    ax.axvline(m.optimal, **OPTIMAL)
    what = getattr(m, "what", "exact value")
    runs = "seeds" if what == "exact value" else "runs"
    ax.set(xlabel=f"final {what} tau", ylabel=f"fraction of {runs} above tau", ylim=(-0.02, 1.02))
    ax.set_title(wrapped(f"{m.maze}: performance profile, {m.seeds}", COLUMN))
    ax.grid(True)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=6)
    return ax


def plot_improvement(m: Any, *, ax: Axes | None = None) -> Axes:
    """P(best > other) for a seed of each, with its interval, one row per other method."""
    ax = ax if ax is not None else new_figure(COLUMN, 0.7 + 0.24 * max(1, len(m.improvement))).subplots()
    others = list(m.improvement)
    if not others:
        why = f"only {m.best} ran here" if len(m.curves) < 2 else "every method ties for best"
        ax.text(0.5, 0.5, f"{why}:\nnothing to compare", ha="center", va="center", color="0.3")
        ax.set_axis_off()
        return ax
    for i, label in enumerate(others):
        e = m.improvement[label]
        if np.isfinite(e.lo):
            ax.barh(i, e.hi - e.lo, left=e.lo, height=0.6, color=look(label).colour, alpha=0.75, lw=0)
        ax.plot([e.point, e.point], [i - 0.35, i + 0.35], color="black", lw=1.2)
    ax.axvline(0.5, color="0.5", lw=0.6, ls=(0, (2, 2)))
    ax.set_yticks(range(len(others)), others)
    ax.set_ylim(len(others) - 0.5, -0.5)
    ax.set(xlim=(-0.03, 1.03), xlabel=f"P({m.best} > row's method)")
    ax.set_title(wrapped(f"{m.maze}: probability that a seed of {m.best} ends higher, {m.seeds}", COLUMN))
    ax.grid(True, axis="x")
    return ax


def plot_efficiency(m: Any, *, ax: Axes | None = None) -> Axes:
    """IQM over seeds of the exact value at each evaluation point, with its band (rliable's sample efficiency)."""
    ax = ax if ax is not None else new_figure(COLUMN, 2.4).subplots()
    method_lines(ax, m.curves, lambda c: c.efficiency)
    ax.axhline(m.optimal, **OPTIMAL)
    ax.set(xlabel="episode", ylabel=f"IQM of the {getattr(m, 'what', 'exact value')}")
    count_axis(ax)
    ax.set_title(f"{m.maze}: sample efficiency")
    ax.grid(True)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=6)
    return ax


def reliability_figure(m: Any) -> Any:
    """rliable's three other views side by side: the performance profile, the probability of improvement of the
    best method over each other, and the sample-efficiency curve (one legend of the methods below them)."""
    names = max((len(label) for label in m.improvement), default=10)
    legend_rows = -(-(len(m.curves) + 1) // 4)
    fig = new_figure(PAGE, 2.3 + LINE * legend_rows)
    a, b, c = fig.subplots(1, 3, width_ratios=(1.0, 0.8, 1.0))
    plot_profile(m, ax=a)
    plot_improvement(m, ax=b)
    plot_efficiency(m, ax=c)
    improvement = "Probability of improvement"
    for ax, name in ((a, "Performance profile"), (b, improvement), (c, "Sample efficiency")):
        ax.set_title(name)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    legend_below(fig, a, m.curves)
    top, bottom = 0.3, 0.45 + LINE * legend_rows
    place_row(fig, [a, b, c], [0.55, 0.35 + CHAR * names, 0.6], [1.0, 0.75, 1.0], right=0.12, top=top, bottom=bottom)
    return fig
