"""What the figures of a comparison draw, computed here as plain data (arrays, labels, intervals), so that `figures`
only draws: every interval is drawn from a generator seeded here, and the same folder gives the same figures.

Per maze: each method's learning curves (the return per episode under one smoothing window for the whole
comparison, the exact value and success probability of its deployed policy, the value of its behaviour), and the
views of rliable (Agarwal et al. 2021) on the final exact value of the deployed policy over seeds: interval
estimates of its median, IQM and mean and of the exact optimality gap, a performance profile, the probability of
improvement of the best method over each other one, and the sample-efficiency curve (IQM of the exact value against
episodes). Arrays of per-seed scores have shape (n_seeds,), curves (n_seeds, n_points).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mwurl_cli.analysis.comparable import Comparison, Entry, best_labels, seed_curves, seed_evals
from mwurl_cli.analysis.stats import LEVEL, bootstrap_band, bootstrap_ci, iqm, probability_of_improvement, smooth
from mwurl_cli.folder.layout import POLICY_TABLE_CSV
from mwurl_cli.methods import spec_of

#: Points drawn of a learning curve: a run of millions of episodes is drawn at this many, evenly spread.
CURVE_POINTS = 1000
#: The smoothing window of the return curves: this fraction of the shortest run of the comparison (at least 1).
WINDOW_FRACTION = 1 / 50
#: Resamples of the intervals: of the figures' curves, and of the aggregate estimates.
CURVE_BOOT, ESTIMATE_BOOT = 500, 2000
#: Per-seed lines are drawn for at most this many seeds; more get the interval of the mean instead.
SEED_LINES = 10
METRICS = ("Median", "IQM", "Mean", "Optimality gap")


@dataclass
class Band:
    """A line over x with its 95% interval (lo and hi None where there is none: one seed)."""

    x: np.ndarray
    mean: np.ndarray
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None


@dataclass
class Estimate:
    """A point estimate with its 95% bootstrap interval (lo, hi NaN for one seed)."""

    point: float
    lo: float
    hi: float


@dataclass
class Curve:
    """One method label on one maze as the figures draw it."""

    label: str
    seeds: int
    returns: Band  # the maze's own return per episode, trailing mean over the comparison's window
    value: Band  # the exact value of the deployed policy at the evaluation points
    value_seeds: np.ndarray  # (seeds, points)
    behaviour: np.ndarray | None  # (points,) mean value of what it does while learning, where that differs
    success: Band
    success_seeds: np.ndarray  # (seeds, points)
    efficiency: Band  # IQM over seeds of the exact value at each evaluation point
    estimates: dict[str, Estimate]  # METRICS of the final exact value (and the exact gap)
    finals: np.ndarray  # (seeds,) the final exact value of each seed
    policy: dict[str, np.ndarray] | None = None  # policies.csv rows of its first seed (None: the folder has none)
    table: dict[str, np.ndarray] | None = None  # policy-table.csv rows of its first seed, where the model has them
    policy_seed: int = 0
    figures: list[tuple[Any, dict[str, np.ndarray], dict[str, Any]]] = field(default_factory=list)


@dataclass
class MazeFigures:
    """What the figures of one maze show."""

    maze: str
    maze_text: str | None
    optimal: float
    seeds: str  # "5 seeds", or "3-5 seeds"
    window: int  # episodes in the trailing mean of the return curves
    curves: list[Curve]
    profile: tuple[np.ndarray, dict[str, Band]]  # thresholds tau, and per label the fraction of seeds above each
    best: str  # the summary's best (comparable.best_labels), the first in table order where several tie
    improvement: dict[str, Estimate]  # P(best > label) for every other label
    value_range: tuple[float, float]  # one colour scale for every policy map of the maze


def figure_data(comparison: Comparison, seed: int = 0) -> list[MazeFigures]:
    """The comparison as plain data for `figures`, one entry per maze."""
    rng = np.random.Generator(np.random.PCG64(seed))
    entries = [e for es in comparison.mazes.values() for e in es]
    shortest = min((_episodes(e) for e in entries), default=1)
    window = max(1, int(shortest * WINDOW_FRACTION))
    out = []
    for maze, group in comparison.mazes.items():
        n = sorted({len(e.seeds) for e in group})
        seeds = f"{n[0]} seeds" if len(n) == 1 else f"{n[0]}-{n[-1]} seeds"
        optimal = float(seed_evals(group[0], "optimal")[1][0, -1])
        text = next((t for e in group if (t := e.run.maze_text(maze))), None)
        curves = [_curve(e, window, rng) for e in group]
        finals = {c.label: c.finals for c in curves}
        bests = best_labels(finals) or [curves[0].label]  # the summary's best: its first is the reference
        best = bests[0]
        improvement = {c.label: _improvement(finals[best], c.finals, rng) for c in curves if c.label not in bests}
        out.append(
            MazeFigures(
                maze, text, optimal, seeds, window, curves, _profile(finals, rng), best, improvement, _range(curves)
            )
        )
    return out


def _episodes(entry: Entry) -> int:
    rows = entry.run.rows_of("episodes")[(entry.method, entry.maze, entry.seeds[0])]
    return rows.stop - rows.start if isinstance(rows, slice) else len(rows)


def _curve(e: Entry, window: int, rng: np.random.Generator) -> Curve:
    returns = seed_curves(e)
    shown = np.unique(np.linspace(0, returns.shape[1] - 1, CURVE_POINTS).round().astype(np.int64))
    smoothed = smooth(returns, window, shown)
    points, value = seed_evals(e, "value")
    success = seed_evals(e, "success")[1]
    behaviour = seed_evals(e, "behaviour_value")[1].mean(axis=0)
    differs = np.isfinite(behaviour).all() and not np.allclose(behaviour, value.mean(axis=0))
    finals = value[:, -1]
    gaps = seed_evals(e, "gap")[1][:, -1]
    curve = Curve(
        e.label,
        len(e.seeds),
        _band(shown + 1, smoothed, rng),
        _band(points, value, rng),
        value,
        behaviour if differs else None,
        _band(points, success, rng),
        success,
        _efficiency(points, value, rng),
        _estimates(finals, gaps, rng),
        finals,
        policy_seed=e.seeds[0],
    )
    _extras(e, curve)
    return curve


def _band(x: np.ndarray, curves: np.ndarray, rng: np.random.Generator) -> Band:
    if curves.shape[0] < 2:
        return Band(x, curves.mean(axis=0))
    lo, hi = bootstrap_band(curves, rng, CURVE_BOOT)
    return Band(x, curves.mean(axis=0), lo, hi)


def _efficiency(x: np.ndarray, curves: np.ndarray, rng: np.random.Generator) -> Band:
    """IQM over seeds of each evaluation point, with a percentile-bootstrap band (resampling whole seeds)."""
    point = iqm(curves, axis=0)
    n = curves.shape[0]
    if n < 2:
        return Band(x, point)
    stats = iqm(curves[rng.integers(0, n, size=(CURVE_BOOT, n))], axis=1)  # (boot, points)
    lo, hi = np.quantile(stats, [(1 - LEVEL) / 2, (1 + LEVEL) / 2], axis=0)
    return Band(x, point, lo, hi)


def _estimates(finals: np.ndarray, gaps: np.ndarray, rng: np.random.Generator) -> dict[str, Estimate]:
    """The interval estimates of the final exact value (median, IQM, mean) and of the exact optimality gap."""
    out = {}
    for name, scores, statistic in (
        ("Median", finals, np.median),
        ("IQM", finals, iqm),
        ("Mean", finals, np.mean),
        ("Optimality gap", gaps, np.mean),
    ):
        lo, hi = bootstrap_ci(scores, statistic=statistic, rng=rng, n_boot=ESTIMATE_BOOT)
        out[name] = Estimate(float(statistic(scores)), lo, hi)
    return out


def _improvement(best: np.ndarray, other: np.ndarray, rng: np.random.Generator) -> Estimate:
    """P(X > Y) + P(X = Y) / 2 for a seed of the best method against one of another, with an interval from
    resampling each method's seeds (the resamples drawn one by one, their probabilities counted together)."""
    point = probability_of_improvement(best, other)
    nb, no = len(best), len(other)
    if nb < 2 or no < 2:
        return Estimate(point, np.nan, np.nan)
    picks = _resamples(rng, nb, no)
    xs, ys = best[picks[:, :nb]], other[picks[:, nb:]]
    step = max(1, 4_000_000 // (nb * no))  # resamples counted at once: a few million pairs
    draws = np.concatenate([_pairs(xs[i : i + step], ys[i : i + step]) for i in range(0, ESTIMATE_BOOT, step)])
    lo, hi = np.quantile(draws, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    return Estimate(point, float(lo), float(hi))


def _resamples(rng: np.random.Generator, nb: int, no: int) -> np.ndarray:
    """ESTIMATE_BOOT rows of nb indices below nb then no below no, drawn in the order of one integers(0, nb, nb)
    and one integers(0, no, no) call per row (with nb = no that is one call: the same stream, drawn at once)."""
    if nb == no:
        return rng.integers(0, nb, size=(ESTIMATE_BOOT, 2 * nb))
    return np.array([np.concatenate([rng.integers(0, nb, nb), rng.integers(0, no, no)]) for _ in range(ESTIMATE_BOOT)])


def _pairs(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """probability_of_improvement of each row of xs against the same row of ys: the same halves, summed exactly."""
    x, y = xs[:, :, None], ys[:, None, :]
    u = (x > y).sum(axis=(1, 2)) + 0.5 * (x == y).sum(axis=(1, 2))
    return u / (xs.shape[1] * ys.shape[1])


def _profile(finals: dict[str, np.ndarray], rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Band]]:
    """The fraction of seeds whose final exact value is above each threshold tau (rliable's performance profile),
    tau over the range of every method's final values, with a band from resampling seeds."""
    every = np.concatenate(list(finals.values()))
    lo, hi = float(every.min()), float(every.max())
    tau = np.linspace(lo - 0.02 * (hi - lo + 1e-12), hi + 0.02 * (hi - lo + 1e-12), 101)
    out = {}
    for label, x in finals.items():
        above = (x[:, None] > tau[None, :]).astype(float)
        out[label] = _band(tau, above, rng)
    return tau, out


def _range(curves: list[Curve]) -> tuple[float, float]:
    values = [c.policy["value"] for c in curves if c.policy is not None and len(c.policy["value"])]
    values += [c.table["value"] for c in curves if c.table is not None]
    if not values:
        return (0.0, 1.0)
    every = np.concatenate(values)
    return float(every.min()), float(every.max())


def _extras(e: Entry, curve: Curve) -> None:
    """The policy rows of the first seed and the method's own figures with their rows and parameters."""
    if "policies.csv" in e.run.extras and e.run.maze_text(e.maze):
        curve.policy = _rows_of(e.run.extras["policies.csv"], e, [e.seeds[0]])
    if POLICY_TABLE_CSV in e.run.extras:
        table = _rows_of(e.run.extras[POLICY_TABLE_CSV], e, [e.seeds[0]])
        curve.table = table if len(table["state"]) else None
    params = (e.run.config.get("methods") or {}).get(e.method) or {}
    own = [(f, _rows_of(e.run.extras[f.log], e, e.seeds)) for f in spec_of(e.method).figures if f.log in e.run.extras]
    # a log another variant of the method wrote (experts.csv beside mistakes.csv) holds no row of this one
    curve.figures = [(f, rows, params) for f, rows in own if len(rows.get("seed", ()))]


def _rows_of(table: dict[str, np.ndarray], entry: Entry, seeds: list[int]) -> dict[str, np.ndarray]:
    mask = (table["maze"] == entry.maze) & (table["method"] == entry.method) & np.isin(table["seed"], seeds)
    return {k: v[mask] for k, v in table.items()}
