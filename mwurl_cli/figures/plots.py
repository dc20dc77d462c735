"""matplotlib figures of a comparison; each `plot_*` draws on one Axes (ax=None makes one) and returns it.

The figures draw plain data (`compare.figure_data` makes it: one `MazeFigures` per maze, one `Curve` per method
label); this module imports neither the comparison nor the config, and a method's own figures are its own
`FigureSpec.draw`. Only `mwurl compare` imports this module. It uses the non-interactive Agg backend, keeps no
pyplot state between calls (figures are created with `Figure`, not `pyplot`), and saves in one place, `save_figure`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from mwurl_cli import signals
from mwurl_cli.analysis.stats import bootstrap_band, bootstrap_ci, iqm, smooth  # noqa: E402
from mwurl_cli.model.maze import CLIFF, GOAL, HOLE, START, WALL, parse_maze  # noqa: E402

#: Okabe-Ito colours (distinguishable with colour-vision deficiencies), brown in place of black (the optimum's line).
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#8C564B", "#56B4E9", "#F0E442")
STYLE = {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8, "figure.dpi": 100}
INTERVAL = "95% percentile-bootstrap CI over seeds"
#: Points drawn of a learning curve: a run of millions of episodes is drawn at this many, evenly spread.
CURVE_POINTS = 2000


def colours(mazes: list[Any]) -> dict[str, str]:
    """One colour per method label, the same in every figure of the comparison."""
    labels = list(dict.fromkeys(c.label for m in mazes for c in m.curves))
    return {label: PALETTE[i % len(PALETTE)] for i, label in enumerate(labels)}


def _axes(ax: Axes | None) -> Axes:
    return ax if ax is not None else Figure(figsize=(5, 3.5)).subplots()


def _band(ax: Axes, x: np.ndarray, curves: np.ndarray, colour: str, label: str, rng: np.random.Generator) -> None:
    mean = curves.mean(axis=0)
    ax.plot(x, mean, color=colour, lw=1.5, label=label)
    lo, hi = bootstrap_band(curves, rng)
    if np.isfinite(lo).all():
        ax.fill_between(x, lo, hi, color=colour, alpha=0.2, lw=0)


def plot_learning_curves(curves: list[Any], colour: dict[str, str], *, window: int, ax: Axes | None = None) -> Axes:
    """The maze's own return per episode, trailing mean over `window` episodes, mean and CI band across seeds."""
    ax = _axes(ax)
    rng = np.random.Generator(np.random.PCG64(1))
    for c in curves:
        # at most CURVE_POINTS points of the trailing mean (over window >= n/50 episodes): the same line to the eye,
        # and a band of millions of episodes no longer takes n_boot x episodes floats
        shown = np.unique(np.linspace(0, c.returns.shape[1] - 1, CURVE_POINTS).round().astype(np.int64))
        _band(ax, shown + 1, smooth(c.returns, window, shown), colour[c.label], c.label, rng)
    ax.set(xlabel="episode", ylabel=f"return (mean of last {window} episodes)", title="Return per episode")
    ax.grid(alpha=0.3)
    return ax


def plot_exact(
    curves: list[Any], colour: dict[str, str], column: str, *, optimal: float | None = None, ax: Axes | None = None
) -> Axes:
    """The exact `value` (with the optimum as a dashed line) or `success` probability of each method's policy."""
    ax = _axes(ax)
    rng = np.random.Generator(np.random.PCG64(2))
    for c in curves:
        _band(ax, c.points, getattr(c, column), colour[c.label], c.label, rng)
        if column == "value" and np.isfinite(c.behaviour).all() and not np.allclose(c.behaviour, c.value):
            ax.plot(
                c.points, c.behaviour.mean(axis=0), color=colour[c.label], lw=1.2, ls=":", label=f"{c.label}: behaviour"
            )
    if column == "value":
        if optimal is not None:
            ax.axhline(optimal, color="black", ls="--", lw=1, label="optimal")
        ax.set(
            ylabel="exact value (expected return)",
            title="Exact value: deployed policy (solid), behaviour while learning (dotted)",
        )
    else:
        ax.set(ylabel="P(goal within max_steps)", title="Exact success probability", ylim=(-0.02, 1.02))
    ax.set(xlabel="episode")
    ax.grid(alpha=0.3)
    return ax


def plot_final_performance(curves: list[Any], colour: dict[str, str], *, ax: Axes | None = None) -> Axes:
    """IQM over seeds of the final return, with its bootstrap interval, one row per method."""
    ax = _axes(ax)
    rng = np.random.Generator(np.random.PCG64(3))
    for i, c in enumerate(curves):
        point = float(iqm(c.finals))
        lo, hi = bootstrap_ci(c.finals, statistic=iqm, rng=rng)
        if np.isfinite(lo):
            ax.plot([lo, hi], [i, i], color=colour[c.label], lw=6, alpha=0.45, solid_capstyle="butt")
        ax.plot([point], [i], "o", color=colour[c.label], ms=6)
    ax.set_yticks(range(len(curves)), [c.label for c in curves])
    ax.invert_yaxis()
    ax.set(xlabel="final return (IQM, last 10% of episodes)", title="Final performance (IQM, 95% CI)")
    ax.grid(alpha=0.3, axis="x")
    return ax


VALUE_MAP = LinearSegmentedColormap.from_list("value", ["#b2182b", "#f7f7f7", "#2166ac"])
ARROW = {0: (0, 1), 1: (1, 0), 2: (0, -1), 3: (-1, 0)}  # action -> (dx, dy) with y pointing up on the page


def plot_policy(maze_text: str, policy: dict[str, np.ndarray], *, title: str, ax: Axes | None = None) -> Axes:
    """Arrows of the most probable action (length = its probability) on cells shaded by exact state value."""
    ax = _axes(ax)
    maze = parse_maze(maze_text)
    h, w = maze.height, maze.width
    values = np.full((h, w), np.nan)
    values[policy["row"], policy["col"]] = policy["value"]
    live = np.array([[maze.rows[r][c] not in (WALL, GOAL, HOLE, CLIFF) for c in range(w)] for r in range(h)])
    shown = np.where(live, values, np.nan)
    image = ax.imshow(shown, cmap=VALUE_MAP, extent=(-0.5, w - 0.5, h - 0.5, -0.5))
    for r, row in enumerate(maze.rows):
        for c, ch in enumerate(row):
            if ch == WALL:
                ax.add_patch(matplotlib.patches.Rectangle((c - 0.5, r - 0.5), 1, 1, color="#333333"))
            elif ch in (GOAL, HOLE, CLIFF):
                ax.text(
                    c,
                    r,
                    ch,
                    ha="center",
                    va="center",
                    fontsize=8,
                    weight="bold",
                    color={GOAL: "#1a9641", HOLE: "#2c7bb6", CLIFF: "#d7191c"}[ch],
                )
            elif ch == START:
                ax.text(c - 0.42, r - 0.42, "S", ha="left", va="top", fontsize=6, weight="bold")
    probs = np.stack([policy[k] for k in ("up", "right", "down", "left")], axis=1)
    for i in range(len(probs)):
        r, c = policy["row"][i], policy["col"][i]
        if not live[r, c]:
            continue
        a = int(np.argmax(probs[i]))
        dx, dy = ARROW[a]
        size = 0.38 * probs[i, a]
        ax.annotate(
            "",
            xy=(c + dx * size, r - dy * size),
            xytext=(c - dx * size, r + dy * size),
            arrowprops={"arrowstyle": "->", "lw": 1.0, "color": "black"},
        )
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title)
    ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="exact state value")
    return ax


def save_figure(fig: Figure, path: Path) -> Path:
    """Write a figure; the one place where figures are saved (and where a Ctrl-C stops the drawing)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight", dpi=150)
    signals.check()
    return path


def draw_comparison(mazes: list[Any], folder: Path, fmt: str) -> list[Path]:
    """Every figure of a comparison, one set per maze (see `compare.figure_data`); returns the files written."""
    import matplotlib.pyplot as plt  # only for the style context; figures are not registered with pyplot

    colour = colours(mazes)
    paths = []
    with plt.rc_context(STYLE):
        for m in mazes:
            paths.append(save_figure(_learning_figure(m, colour), folder / f"{m.maze}-learning.{fmt}"))
            paths += _policy_figure(m, folder, fmt)
            paths += _policy_table_figure(m, folder, fmt)
            for c in m.curves:
                for spec, table in c.figures:
                    fig = Figure(figsize=(6, 4), layout="constrained")
                    ax = fig.subplots()
                    spec.draw(table, ax, PALETTE)
                    ax.set_title(f"{m.maze}, {c.label}: {spec.title} ({len(c.finals)} seeds)")
                    paths.append(save_figure(fig, folder / f"{m.maze}-{_slug(c.label)}-{spec.suffix}.{fmt}"))
    return paths


def _learning_figure(m: Any, colour: dict[str, str]) -> Figure:
    window = max(1, m.curves[0].returns.shape[1] // 50)
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    (a, b), (c, d) = fig.subplots(2, 2)
    plot_learning_curves(m.curves, colour, window=window, ax=a)
    plot_exact(m.curves, colour, "value", optimal=m.optimal, ax=b)
    plot_exact(m.curves, colour, "success", ax=c)
    plot_final_performance(m.curves, colour, ax=d)
    handles, labels = b.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 8))
    fig.suptitle(f"{m.maze}: {m.seeds}; lines are means, bands and bars the {INTERVAL}")
    return fig


def _policy_figure(m: Any, folder: Path, fmt: str) -> list[Path]:
    shown = [c for c in m.curves if c.policy is not None]
    if not shown or not m.maze_text:
        return []
    cols = min(3, len(shown))
    rows = -(-len(shown) // cols)
    fig = Figure(figsize=(3.8 * cols, 3.4 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax in axes[len(shown) :]:
        ax.set_axis_off()
    for ax, c in zip(axes, shown, strict=False):
        plot_policy(m.maze_text, c.policy, title=f"{c.label} (seed {c.policy_seed})", ax=ax)
    fig.suptitle(
        f"{m.maze}: final policies (arrow: most probable action, length: its probability) on exact state values"
    )
    return [save_figure(fig, folder / f"{m.maze}-policies.{fmt}")]


#: States listed in the policy table figure of a model without a grid (policy-table.csv holds them all).
TABLE_ROWS = 40


def _policy_table_figure(m: Any, folder: Path, fmt: str) -> list[Path]:
    """A model without a grid (Taxi): its first states, each with every method's exact value and chosen action."""
    shown = [c for c in m.curves if c.table is not None]
    if not shown:
        return []
    first = shown[0].table
    n = min(TABLE_ROWS, len(first["state"]))
    cells = [
        [str(first["label"][i])]
        + [f"{c.table['value'][i]:.4g}  {c.table['action'][i]} ({c.table['probability'][i]:.2f})" for c in shown]
        for i in range(n)
    ]
    fig = Figure(figsize=(3.0 + 2.2 * len(shown), 0.6 + 0.2 * n), layout="constrained")
    ax = fig.subplots()
    ax.set_axis_off()
    header = ["state"] + [f"{c.label} (seed {c.policy_seed})" for c in shown]
    table = ax.table(cellText=cells, colLabels=header, loc="upper center", cellLoc="left", colLoc="left")
    table.auto_set_font_size(False)
    table.set_fontsize(7)
    table.auto_set_column_width(list(range(len(header))))
    ax.set_title(
        f"{m.maze}: final policies (exact value, most probable action and its probability); the first {n} of "
        f"{len(first['state'])} states, all in policy-table.csv",
        fontsize=9,
    )
    return [save_figure(fig, folder / f"{m.maze}-policies.{fmt}")]


def _slug(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in label).strip("-")


def draw_sweep(panels: list[Any], heats: list[Any], folder: Path, fmt: str) -> list[Path]:
    """A sweep's figures (see `study`): a sensitivity figure per maze and parameter, a heatmap per method that
    varies two keys; returns the files written."""
    import matplotlib.pyplot as plt  # only for the style context

    paths = []
    with plt.rc_context(STYLE):
        for panel in panels:
            fig = Figure(figsize=(6.4, 4.2), layout="constrained")
            plot_sensitivity(panel, ax=fig.subplots())
            paths.append(save_figure(fig, folder / f"{panel.maze}-sweep-{_slug(panel.name)}.{fmt}"))
        for heat in heats:
            fig = Figure(figsize=(1.2 + 0.9 * len(heat.x), 1.4 + 0.6 * len(heat.y)), layout="constrained")
            plot_heatmap(heat, ax=fig.subplots())
            paths.append(save_figure(fig, folder / f"{heat.maze}-{_slug(heat.method)}-heatmap.{fmt}"))
    return paths


def plot_sensitivity(panel: Any, *, ax: Axes | None = None) -> Axes:
    """Performance against one parameter in the manner of Sutton & Barto's Figure 6.3: per method, the exact value
    of the deployed policy at the end (asymptotic, solid) and over the first 10% of training (interim, dashed), each
    with its interval; on a log axis where the sweep is."""
    ax = _axes(ax)
    for i, line in enumerate(panel.lines):
        colour = PALETTE[i % len(PALETTE)]
        x = np.array(line.x, dtype=float) if panel.numeric else np.arange(len(line.x))
        over = f" (mean over {', '.join(k.split('.')[-1] for k in line.marginal)})" if line.marginal else ""
        for measure, style, what in (("value", "-", "asymptotic"), ("interim", "--", "interim")):
            mean, lo, hi = line.y[measure]
            kw = {"color": colour, "ls": style if not panel.random else "none", "marker": "o", "ms": 3.5}
            ax.plot(x, mean, label=f"{line.method}, {what}{over}", **kw)
            if np.isfinite(lo).all():
                if panel.random:
                    ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], fmt="none", ecolor=colour, alpha=0.5)
                else:
                    ax.fill_between(x, lo, hi, color=colour, alpha=0.15 if style == "-" else 0.08, lw=0)
        if not panel.numeric:
            ax.set_xticks(np.arange(len(line.x)), [str(v) for v in line.x])
    if panel.log:
        ax.set_xscale("log")
    ax.set(xlabel=panel.name, ylabel="exact value of the deployed policy")
    ax.set_title(
        f"{panel.maze}: sensitivity to {panel.name}; {panel.seeds} tuning seeds a point, bands: {INTERVAL}",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return ax


def plot_heatmap(heat: Any, *, ax: Axes | None = None) -> Axes:
    """The asymptotic exact value of one method over the grid of its two swept keys, each cell labelled."""
    ax = _axes(ax)
    image = ax.imshow(heat.z, cmap=VALUE_MAP, origin="lower", aspect="auto")
    ax.set_xticks(np.arange(len(heat.x)), [str(v) for v in heat.x])
    ax.set_yticks(np.arange(len(heat.y)), [str(v) for v in heat.y])
    for (r, c), v in np.ndenumerate(heat.z):
        if np.isfinite(v):
            ax.text(c, r, f"{v:.3g}", ha="center", va="center", fontsize=7)
    ax.set(xlabel=heat.keys[0], ylabel=heat.keys[1])
    ax.set_title(f"{heat.maze}, {heat.method}: exact value at the end, mean over {heat.seeds} tuning seeds", fontsize=9)
    ax.figure.colorbar(image, ax=ax, label="exact value")
    return ax
