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

from mwurl_cli.figures.jobs import SEED_LINES
from mwurl_cli.figures.style import (
    COLUMN,
    LINE,
    OPTIMAL,
    PAGE,
    VECTOR,
    count_axis,
    label_room,
    look,
    new_figure,
    place_row,
)

BAND_ALPHA, SEED_ALPHA = 0.18, 0.3
#: A method whose mean swings, reversing by more than a twentieth of the panel's range at more than this share of
#: its points, is drawn thin and under the others, its band fainter: its swings would hide the rest.
SWING_SHARE = 0.25


def _axes(ax: Axes | None) -> Axes:
    return ax if ax is not None else new_figure(COLUMN, 2.4).subplots()


def method_lines(
    ax: Axes, curves: list[Any], band_of: Any, seeds_of: Any = None, seed_lines: int = 0, steps: bool = False
) -> None:
    """Each method's mean line with its markers, and its band (or, with few seeds, each seed as a thin line); a
    method that swings (see SWING_SHARE) first, thin and faint, under the others. `steps`: drawn as steps (a
    performance profile)."""
    bands = [band_of(c) for c in curves]
    every = np.concatenate([b.mean for b in bands]) if bands else np.zeros(1)
    span = float(np.nanmax(every) - np.nanmin(every)) if np.isfinite(every).any() else 0.0
    swinging = [_swings(b.mean, span) for b in bands]
    step = {"drawstyle": "steps-post"} if steps else {}
    for k in sorted(range(len(curves)), key=lambda i: not swinging[i]):
        c, band, thin = curves[k], bands[k], swinging[k]
        style = look(c.label)
        faint = 0.4 if thin else 1.0
        if c.seeds <= seed_lines and seeds_of is not None:
            seeds = {"color": style.colour, "lw": 0.5, "alpha": SEED_ALPHA * faint, "ls": style.dashes, "zorder": 1}
            ax.plot(band.x, seeds_of(c).T, **seeds, **step)
        elif band.lo is not None:
            ax.fill_between(
                band.x, band.lo, band.hi, color=style.colour, alpha=BAND_ALPHA * faint, lw=0, zorder=1,
                rasterized=VECTOR["on"], step="post" if steps else None,
            )  # fmt: skip
        line = {**style.marked(k, len(curves), len(band.x)), "label": c.label, "zorder": 1.5 if thin else 2.5}
        ax.plot(band.x, band.mean, **line, **({"lw": 0.6, "alpha": 0.8} if thin else {}), **step)


def legend_below(fig: Any, ax: Axes, curves: list[Any]) -> None:
    """One legend of the methods below the panels, from `ax`'s lines, in the methods' order (whatever order they
    were drawn in), four to a row."""
    handles, labels = ax.get_legend_handles_labels()
    order = {c.label: i for i, c in enumerate(curves)}
    pairs = sorted(zip(handles, labels, strict=True), key=lambda h: order.get(h[1], len(order)))
    handles, labels = [h for h, _ in pairs], [label for _, label in pairs]
    fig.legend(handles, labels, loc="lower center", ncols=min(len(labels), 4), bbox_to_anchor=(0.5, 0.0))


def _swings(mean: np.ndarray, span: float) -> bool:
    """Whether a mean line reverses, by more than a twentieth of `span`, at more than SWING_SHARE of its points."""
    steps = np.diff(mean[np.isfinite(mean)])
    steps = steps[np.abs(steps) > 0.05 * span] if span > 0 else steps[:0]
    return len(mean) >= 8 and int(np.sum(np.sign(steps[1:]) != np.sign(steps[:-1]))) > SWING_SHARE * len(mean)


def plot_returns(curves: list[Any], window: int, *, ax: Axes | None = None) -> Axes:
    """The maze's own return per episode, the trailing mean over `window` episodes, mean over seeds and its band."""
    ax = _axes(ax)
    method_lines(ax, curves, lambda c: c.returns, None, 0)
    _robust_limits(ax, {c.label: c.returns.mean for c in curves})
    ax.set(xlabel="episode", ylabel=f"return, mean of {window} episode{'s' if window > 1 else ''}")
    count_axis(ax)
    ax.set_title("Return per episode")
    ax.grid(True)
    return ax


def plot_value(curves: list[Any], optimal: float, seed_lines: int, *, ax: Axes | None = None) -> Axes:
    """The exact value of each method's deployed policy, and (thin dotted) of its behaviour while learning."""
    ax = _axes(ax)
    method_lines(ax, curves, lambda c: c.value, lambda c: c.value_seeds, seed_lines)
    for c in curves:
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
    method_lines(ax, curves, lambda c: c.success, lambda c: c.success_seeds, seed_lines)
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


def learning_figure(m: Any, seed_lines: int = SEED_LINES) -> Any:
    """The three learning panels of a maze side by side, with one legend of the methods below them."""
    legend_rows = -(-(len(m.curves) + 1) // 4)
    fig = new_figure(PAGE, 2.2 + LINE * legend_rows)
    a, b, c = fig.subplots(1, 3)
    plot_returns(m.curves, m.window, ax=a)
    plot_value(m.curves, m.optimal, seed_lines, ax=b)
    plot_success(m.curves, seed_lines, ax=c)
    legend_below(fig, b, m.curves)
    top, bottom = 0.3, 0.45 + LINE * legend_rows
    place_row(fig, [a, b, c], [label_room(ax) + 0.1 for ax in (a, b, c)], [1, 1, 1], right=0.12, top=top, bottom=bottom)
    return fig
