"""matplotlib figures of a comparison; each `plot_*` draws on one Axes (ax=None makes one) and returns it.

Only `mwurl compare` imports this module. It uses the non-interactive Agg backend, keeps no pyplot state between
calls (figures are created with `Figure`, not `pyplot`), and saves in one place, `save_figure`.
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
from mwurl_cli.compare import Comparison, Entry, final_returns, seed_curves, seed_evals  # noqa: E402
from mwurl_cli.config import base_method  # noqa: E402
from mwurl_cli.maze import CLIFF, GOAL, HOLE, START, WALL, parse_maze  # noqa: E402
from mwurl_cli.stats import bootstrap_band, bootstrap_ci, iqm, smooth  # noqa: E402

#: Okabe-Ito colours (distinguishable with colour-vision deficiencies), brown in place of black (the optimum's line).
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#8C564B", "#56B4E9", "#F0E442")
STYLE = {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8, "figure.dpi": 100}
INTERVAL = "95% percentile-bootstrap CI over seeds"


def colours(comparison: Comparison) -> dict[str, str]:
    """One colour per method label, the same in every figure of the comparison."""
    labels = list(dict.fromkeys(e.label for entries in comparison.mazes.values() for e in entries))
    return {label: PALETTE[i % len(PALETTE)] for i, label in enumerate(labels)}


def _axes(ax: Axes | None) -> Axes:
    return ax if ax is not None else Figure(figsize=(5, 3.5)).subplots()


def _band(ax: Axes, x: np.ndarray, curves: np.ndarray, colour: str, label: str, rng: np.random.Generator) -> None:
    mean = curves.mean(axis=0)
    ax.plot(x, mean, color=colour, lw=1.5, label=label)
    lo, hi = bootstrap_band(curves, rng)
    if np.isfinite(lo).all():
        ax.fill_between(x, lo, hi, color=colour, alpha=0.2, lw=0)


def plot_learning_curves(entries: list[Entry], colour: dict[str, str], *, window: int, ax: Axes | None = None) -> Axes:
    """The maze's own return per episode, trailing mean over `window` episodes, mean and CI band across seeds."""
    ax = _axes(ax)
    rng = np.random.Generator(np.random.PCG64(1))
    for e in entries:
        curves = smooth(seed_curves(e), window)
        _band(ax, np.arange(1, curves.shape[1] + 1), curves, colour[e.label], e.label, rng)
    ax.set(xlabel="episode", ylabel=f"return (mean of last {window} episodes)", title="Return per episode")
    ax.grid(alpha=0.3)
    return ax


def plot_exact(entries: list[Entry], colour: dict[str, str], column: str, *, ax: Axes | None = None) -> Axes:
    """The exact `value` (with the optimum as a dashed line) or `success` probability of each method's policy."""
    ax = _axes(ax)
    rng = np.random.Generator(np.random.PCG64(2))
    for e in entries:
        points, curves = seed_evals(e, column)
        _band(ax, points, curves, colour[e.label], e.label, rng)
    if column == "value":
        points, optimal = seed_evals(entries[0], "optimal")
        ax.axhline(optimal[0, -1], color="black", ls="--", lw=1, label="optimal")
        ax.set(ylabel="exact value of the policy (expected return)", title="Exact value of the learned policy")
    else:
        ax.set(ylabel="P(goal within max_steps)", title="Exact success probability", ylim=(-0.02, 1.02))
    ax.set(xlabel="episode")
    ax.grid(alpha=0.3)
    return ax


def plot_final_performance(entries: list[Entry], colour: dict[str, str], *, ax: Axes | None = None) -> Axes:
    """IQM over seeds of the final return, with its bootstrap interval, one row per method."""
    ax = _axes(ax)
    rng = np.random.Generator(np.random.PCG64(3))
    for i, e in enumerate(entries):
        f = final_returns(e)
        point = float(iqm(f))
        lo, hi = bootstrap_ci(f, statistic=iqm, rng=rng)
        if np.isfinite(lo):
            ax.plot([lo, hi], [i, i], color=colour[e.label], lw=6, alpha=0.45, solid_capstyle="butt")
        ax.plot([point], [i], "o", color=colour[e.label], ms=6)
    ax.set_yticks(range(len(entries)), [e.label for e in entries])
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


def plot_regret(experts: dict[str, np.ndarray], *, ax: Axes | None = None) -> Axes:
    """policy-experts' cumulative regret against the best policy in hindsight and the theorem's bound, per seed."""
    ax = _axes(ax)
    for i, seed in enumerate(np.unique(experts["seed"])):
        sel = experts["seed"] == seed
        rounds = experts["round"][sel]
        ax.plot(rounds, experts["regret"][sel], color=PALETTE[0], lw=1, alpha=0.8, label="regret" if i == 0 else None)
        ax.plot(
            rounds,
            experts["bound"][sel],
            color=PALETTE[1],
            lw=1,
            ls="--",
            alpha=0.8,
            label="bound: eta sum|m(i*)| + ln N / eta" if i == 0 else None,
        )
    ax.set(xlabel="round", ylabel="cumulative loss difference", title="policy-experts: regret vs the theorem's bound")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    return ax


def plot_strategy_weights(feedback: dict[str, np.ndarray], *, ax: Axes | None = None) -> Axes:
    """reward-experts' normalized strategy weights after each round (mean over seeds) and the ratings given."""
    ax = _axes(ax)
    rounds = np.unique(feedback["round"])
    for k, name in enumerate(dict.fromkeys(feedback["strategy"].tolist())):
        sel = feedback["strategy"] == name
        mean = [feedback["weight_after"][sel & (feedback["round"] == r)].mean() for r in rounds]
        ax.plot(rounds, mean, color=PALETTE[k % len(PALETTE)], lw=1.5, label=f"weight of {name}")
    twin = ax.twinx()
    first = feedback["strategy"] == feedback["strategy"][0]
    twin.scatter(feedback["round"][first], feedback["rating"][first], s=8, color="grey", alpha=0.6, label="rating H")
    twin.set(ylabel="rating H", ylim=(-1.1, 1.1))
    ax.set(
        xlabel="round",
        ylabel="normalized weight (mean over seeds)",
        ylim=(-0.02, 1.02),
        title="reward-experts: strategy weights and ratings",
    )
    lines, labels = ax.get_legend_handles_labels()
    more, more_labels = twin.get_legend_handles_labels()
    ax.legend(lines + more, labels + more_labels, loc="center right")
    ax.grid(alpha=0.3)
    return ax


def save_figure(fig: Figure, path: Path) -> Path:
    """Write a figure; the one place where figures are saved (and where a Ctrl-C stops the drawing)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight", dpi=150)
    signals.check()
    return path


def _select(table: dict[str, np.ndarray], entry: Entry) -> dict[str, np.ndarray]:
    mask = (table["maze"] == entry.maze) & (table["method"] == entry.method) & np.isin(table["seed"], entry.seeds)
    return {k: v[mask] for k, v in table.items()}


def draw_comparison(comparison: Comparison, rows: list[dict[str, Any]], folder: Path, fmt: str) -> list[Path]:
    """Every figure of a comparison, one set per maze; returns the files written."""
    import matplotlib.pyplot as plt  # only for the style context; figures are not registered with pyplot

    colour = colours(comparison)
    paths = []
    with plt.rc_context(STYLE):
        for maze, entries in comparison.mazes.items():
            n = sorted({len(e.seeds) for e in entries})
            seeds = f"{n[0]} seeds" if len(n) == 1 else f"{n[0]}-{n[-1]} seeds"
            episodes = seed_curves(entries[0]).shape[1]
            window = max(1, episodes // 50)
            fig = Figure(figsize=(11, 7.5), layout="constrained")
            (a, b), (c, d) = fig.subplots(2, 2)
            plot_learning_curves(entries, colour, window=window, ax=a)
            plot_exact(entries, colour, "value", ax=b)
            plot_exact(entries, colour, "success", ax=c)
            plot_final_performance(entries, colour, ax=d)
            handles, labels = b.get_legend_handles_labels()
            fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 8))
            fig.suptitle(f"{maze}: {seeds}; lines are means, bands and bars the {INTERVAL}")
            paths.append(save_figure(fig, folder / f"{maze}-learning.{fmt}"))
            paths += _policy_figure(entries, maze, folder, fmt)
            for e in entries:
                if base_method(e.method) == "policy-experts" and "experts.csv" in e.run.extras:
                    fig = Figure(figsize=(6, 4), layout="constrained")
                    ax = plot_regret(_select(e.run.extras["experts.csv"], e), ax=fig.subplots())
                    ax.set_title(f"{maze}, {e.label}: regret vs bound ({len(e.seeds)} seeds, one line each)")
                    paths.append(save_figure(fig, folder / f"{maze}-{_slug(e.label)}-regret.{fmt}"))
                if base_method(e.method) == "reward-experts" and "feedback.csv" in e.run.extras:
                    fig = Figure(figsize=(6, 4), layout="constrained")
                    ax = plot_strategy_weights(_select(e.run.extras["feedback.csv"], e), ax=fig.subplots())
                    ax.set_title(f"{maze}, {e.label}: strategy weights ({len(e.seeds)} seeds) and ratings")
                    paths.append(save_figure(fig, folder / f"{maze}-{_slug(e.label)}-weights.{fmt}"))
    return paths


def _policy_figure(entries: list[Entry], maze: str, folder: Path, fmt: str) -> list[Path]:
    shown = [e for e in entries if "policies.csv" in e.run.extras and e.run.maze_text(maze)]
    if not shown:
        return []
    cols = min(3, len(shown))
    rows = -(-len(shown) // cols)
    fig = Figure(figsize=(3.8 * cols, 3.4 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax in axes[len(shown) :]:
        ax.set_axis_off()
    for ax, e in zip(axes, shown, strict=False):
        policies = e.run.extras["policies.csv"]
        seed = e.seeds[0]
        mask = (policies["maze"] == maze) & (policies["method"] == e.method) & (policies["seed"] == seed)
        plot_policy(
            e.run.maze_text(maze), {k: v[mask] for k, v in policies.items()}, title=f"{e.label} (seed {seed})", ax=ax
        )
    fig.suptitle(f"{maze}: final policies (arrow: most probable action, length: its probability) on exact state values")
    return [save_figure(fig, folder / f"{maze}-policies.{fmt}")]


def _slug(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in label).strip("-")
