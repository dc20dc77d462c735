"""Learning curves of one maze: the return per episode, the exact value and the exact success probability of each
method's deployed policy; each `plot_*` draws on one Axes (ax=None makes one) and returns it.

Curves come with their intervals computed (`analysis.figure_data`): a band is the 95% interval of the mean over
seeds; with few seeds the exact panels draw each seed as a thin line instead (a band over five seeds that disagree
spans the whole range and says less than the seeds themselves). A method whose curve lies far below (or above) the
others does not squash them: the axis is set from the others, and the cut is written on the panel.
"""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from mwurl_cli.figures.style import (
    COLUMN,
    INTERVAL,
    LINE,
    OPTIMAL,
    PAGE,
    VECTOR,
    count_axis,
    label_room,
    look,
    new_figure,
    place_row,
    title_lines,
    wrapped,
)

BAND_ALPHA, SEED_ALPHA = 0.15, 0.3


def _axes(ax: Axes | None) -> Axes:
    return ax if ax is not None else new_figure(COLUMN, 2.4).subplots()


def _band(ax: Axes, band: Any, label: str) -> None:
    style = look(label)
    ax.plot(band.x, band.mean, label=label, **style.line())
    if band.lo is not None:
        ax.fill_between(band.x, band.lo, band.hi, color=style.colour, alpha=BAND_ALPHA, lw=0, rasterized=VECTOR["on"])


def _seeds(ax: Axes, x: np.ndarray, mean: np.ndarray, seeds: np.ndarray, label: str) -> None:
    """Each seed as a thin line, the mean over them as the method's line."""
    style = look(label)
    ax.plot(x, seeds.T, color=style.colour, lw=0.5, alpha=SEED_ALPHA, ls=style.dashes)
    ax.plot(x, mean, label=label, **style.line())


def plot_returns(curves: list[Any], window: int, *, ax: Axes | None = None) -> Axes:
    """The maze's own return per episode, the trailing mean over `window` episodes, mean over seeds and its band."""
    ax = _axes(ax)
    for c in curves:
        _band(ax, c.returns, c.label)
    _robust_limits(ax, {c.label: c.returns.mean for c in curves})
    ax.set(xlabel="episode", ylabel=f"return, mean of {window} episode{'s' if window > 1 else ''}")
    count_axis(ax)
    ax.set_title("Return per episode")
    ax.grid(True)
    return ax


def plot_value(curves: list[Any], optimal: float, seed_lines: int, *, ax: Axes | None = None) -> Axes:
    """The exact value of each method's deployed policy, and (thin dotted) of its behaviour while learning."""
    ax = _axes(ax)
    for c in curves:
        if c.seeds <= seed_lines:
            _seeds(ax, c.value.x, c.value.mean, c.value_seeds, c.label)
        else:
            _band(ax, c.value, c.label)
        if c.behaviour is not None:
            label = f"_{c.label}: behaviour"  # a leading _ keeps it out of the legend
            ax.plot(c.value.x, c.behaviour, color=look(c.label).colour, lw=0.8, ls=(0, (1, 1.2)), label=label)
    ax.axhline(optimal, **OPTIMAL)
    _robust_limits(ax, {c.label: c.value.mean for c in curves}, floor=optimal)
    ax.set(xlabel="episode", ylabel="exact value")
    count_axis(ax)
    ax.set_title("Exact value (dotted: behaviour)")
    ax.grid(True)
    return ax


def plot_success(curves: list[Any], seed_lines: int, *, ax: Axes | None = None) -> Axes:
    """The exact probability that each method's deployed policy reaches a goal within max_steps."""
    ax = _axes(ax)
    for c in curves:
        if c.seeds <= seed_lines:
            _seeds(ax, c.success.x, c.success.mean, c.success_seeds, c.label)
        else:
            _band(ax, c.success, c.label)
    ax.set(xlabel="episode", ylabel="P(goal within max_steps)", ylim=(-0.02, 1.02))
    count_axis(ax)
    ax.set_title("Exact success probability")
    ax.grid(True)
    return ax


def _robust_limits(ax: Axes, lines: dict[str, np.ndarray], floor: float | None = None) -> None:
    """Set the y-range from the methods' lines (their means), not from their bands: a band wider than the lines'
    range by more than a quarter of it is cut at the axis, and among three or more methods the lowest (or highest)
    line is cut where it lies more than twice the others' range beyond them; each cut is named on the panel. The
    first tenth of the episodes (where every method starts far off) is left out of the range."""
    late = {k: v[len(v) // 10 :] for k, v in lines.items() if len(v)}
    if not late:
        return
    lows = sorted((float(np.nanmin(v)), k) for k, v in late.items())
    highs = sorted((float(np.nanmax(v)), k) for k, v in late.items())
    cut_lo = len(late) >= 3 and _beyond(late, lows[0], floor, -1)
    cut_hi = len(late) >= 3 and _beyond(late, highs[-1], floor, +1)
    lo, hi = (lows[1][0] if cut_lo else lows[0][0]), (highs[-2][0] if cut_hi else highs[-1][0])
    if floor is not None:
        hi = max(hi, floor)
    pad = 0.08 * max(hi - lo, 1e-9)
    drawn_lo, drawn_hi = ax.get_ylim()
    lo, hi = max(drawn_lo, lo - pad - (0.25 * (hi - lo) if not cut_lo else 0)), min(drawn_hi, hi + pad)
    ax.set_ylim(lo, hi)
    notes = [f"{lows[0][1]} (down to {lows[0][0]:.4g})"] * cut_lo + [
        f"{highs[-1][1]} (up to {highs[-1][0]:.4g})"
    ] * cut_hi
    if drawn_lo < lo - 1e-9 * abs(lo) and not cut_lo:
        notes.append("bands, first episodes")
    if notes:
        _note(ax, "cut at the axis: " + "; ".join(notes))


def _note(ax: Axes, note: str) -> None:
    """A small note in the corner of the panel its lines cross least, on a white box (6 pt: about 20 a inch)."""
    inches = ax.get_position().width * ax.figure.get_figwidth()
    per_line = max(20, int(inches * 20))
    lines = textwrap.wrap(note, per_line, break_on_hyphens=False)
    tall = len(lines) * 8 / (72 * ax.get_position().height * ax.figure.get_figheight())
    wide = max(map(len, lines)) / per_line
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    points = [((ln.get_xdata() - x0) / (x1 - x0), (ln.get_ydata() - y0) / (y1 - y0)) for ln in ax.lines]
    xs = np.concatenate([np.asarray(x, float) for x, _ in points] or [np.empty(0)])
    ys = np.concatenate([np.asarray(y, float) for _, y in points] or [np.empty(0)])

    def crossed(left: bool, bottom: bool) -> int:
        in_x = ((xs >= 0) & (xs <= wide)) if left else ((xs >= 1 - wide) & (xs <= 1))
        in_y = ((ys >= 0) & (ys <= tall)) if bottom else ((ys >= 1 - tall) & (ys <= 1))  # drawn points only
        return int(np.sum(in_x & in_y))

    left, bottom = min(((True, True), (False, True), (True, False), (False, False)), key=lambda c: crossed(*c))
    box = {"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 1.5}
    ax.text(
        0.01 if left else 0.99,
        0.02 if bottom else 0.98,
        "\n".join(lines),
        transform=ax.transAxes,
        fontsize=6,
        color="0.3",
        ha="left" if left else "right",
        va="bottom" if bottom else "top",
        bbox=box,
        zorder=5,
    )


def _beyond(late: dict[str, np.ndarray], extreme: tuple[float, str], floor: float | None, side: int) -> bool:
    """Whether the extreme line lies more than twice the other lines' range beyond them (side -1 below, +1 above)."""
    value, name = extreme
    rest = [v for k, v in late.items() if k != name]
    rest_lo, rest_hi = min(float(np.nanmin(v)) for v in rest), max(float(np.nanmax(v)) for v in rest)
    span = max(rest_hi - rest_lo, abs(floor or 0) * 0.05, 1e-9)
    return value < rest_lo - 2 * span if side < 0 else value > rest_hi + 2 * span


def learning_figure(m: Any, seed_lines: int) -> Any:
    """The three learning panels of a maze side by side, with one legend of the methods below them."""
    shown = "exact panels: thin lines each seed" if all(cv.seeds <= seed_lines for cv in m.curves) else "bands likewise"
    title = wrapped(f"{m.maze}, {m.seeds}: lines are means over seeds; return band: {INTERVAL}; {shown}", PAGE)
    legend_rows = -(-(len(m.curves) + 1) // 4)
    fig = new_figure(PAGE, 2.2 + LINE * (title_lines(title) + legend_rows))
    a, b, c = fig.subplots(1, 3)
    plot_returns(m.curves, m.window, ax=a)
    plot_value(m.curves, m.optimal, seed_lines, ax=b)
    plot_success(m.curves, seed_lines, ax=c)
    handles, labels = b.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncols=min(len(labels), 4), bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(title, y=1 - 0.04 / fig.get_size_inches()[1], va="top")
    top, bottom = 0.3 + LINE * title_lines(title), 0.45 + LINE * legend_rows
    place_row(fig, [a, b, c], [label_room(ax) + 0.1 for ax in (a, b, c)], [1, 1, 1], right=0.12, top=top, bottom=bottom)
    return fig
