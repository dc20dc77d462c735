"""A suite compared across its mazes, by rliable's definitions, on exact normalized scores.

Each (maze, method, seed) is scored at every evaluation point as `(V - V_uniform) / (V* - V_uniform)`: the deployed
policy's exact value V, the optimum V* and the uniform random policy's value V_uniform, all exact for the same
horizon and start distribution, so the uniform policy scores 0 and the optimum 1. A method's final scores are a
matrix of runs x mazes (its seeds common to every maze), and the aggregates are rliable's:

- IQM: the interquartile mean of every run on every maze together (scipy's trim_mean, 25% off each end);
- median and mean: of the per-maze means over runs;
- optimality gap: 1 - mean(min(score, 1));
- intervals: the stratified bootstrap, runs resampled with replacement within each maze (2,000 resamples, the 2.5th
  and 97.5th percentiles);
- performance profile: the fraction of all runs above each threshold tau, with its stratified band;
- probability of improvement: P(X > Y) + P(X = Y) / 2 for a run of each method on a maze, averaged over mazes;
- sample efficiency: the IQM over runs and mazes at each evaluation point.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mwurl_cli.analysis.comparable import Comparison, best_labels, seed_evals
from mwurl_cli.analysis.figure_data import Band, Estimate
from mwurl_cli.analysis.stats import LEVEL, probability_of_improvement

#: Resamples of an aggregate's interval, and of the profile's and the IQM curve's bands. The median over mazes of
#: per-maze means takes few values (tenths, with 10 seeds), so a percentile can sit on a step of its distribution and
#: an end of the interval move by a whole step with the draws: the bundled suite's reward-experts median ends at 0.85
#: or 0.90 by the draw (P(median <= 0.85) = 0.979, against the 0.975 the interval's end is), at any number of them.
BOOT, CURVE_BOOT = 2000, 500
METRICS = ("Median", "IQM", "Mean", "Optimality gap")


@dataclass
class SuiteCurve:
    """One method across the suite's mazes, as the aggregate figures draw it."""

    label: str
    seeds: int  # runs per maze
    estimates: dict[str, Estimate]
    efficiency: Band
    finals: np.ndarray  # (runs, mazes) the final normalized scores


@dataclass
class SuiteFigures:
    """The suite's aggregates, in the shape the interval-estimate and reliability figures read."""

    maze: str  # what the figures call it: "suite"
    seeds: str  # "50 mazes x 10 seeds"
    curves: list[SuiteCurve]
    profile: tuple[np.ndarray, dict[str, Band]]
    best: str
    improvement: dict[str, Estimate]
    optimal: float = 1.0
    what: str = "normalized score"


def scores(value: np.ndarray, optimal: np.ndarray, uniform: float) -> np.ndarray:
    """The normalized score of exact values against the optimum and the uniform policy (see the module)."""
    return (value - uniform) / (optimal - uniform)


def uniform_values(comparison: Comparison) -> dict[str, float]:
    """The uniform random policy's exact value on each maze of the comparison (from the first folder that ran it,
    on its own copy of the maze), each maze checked scorable against its optimum."""
    from mwurl_cli.config.plan import check_scorable, load_run_config, prepare_mdp
    from mwurl_cli.model.mdp import evaluate_policy, uniform_policy

    configs: dict[Any, Any] = {}
    out = {}
    for maze, entries in comparison.mazes.items():
        run = entries[0].run
        if run.path not in configs:
            configs[run.path] = load_run_config(run.path)
        config = configs[run.path]
        mdp = prepare_mdp(config, next(m for m in config.mazes if m.stem == maze))
        out[maze] = evaluate_policy(mdp, uniform_policy(mdp), config.gamma, config.max_steps, success=False).value
        check_scorable(maze, float(seed_evals(entries[0], "optimal")[1][0, -1]), out[maze])
    return out


def suite_scores(comparison: Comparison, uniform: dict[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray, list]]:
    """Each method label's normalized scores over its seeds common to every maze: (evaluation points,
    scores (runs, mazes, points), the seeds)."""
    out: dict[str, tuple[np.ndarray, np.ndarray, list]] = {}
    labels = list(dict.fromkeys(e.label for es in comparison.mazes.values() for e in es))
    for label in labels:
        entries = [e for es in comparison.mazes.values() for e in es if e.label == label]
        common = sorted(set.intersection(*(set(e.seeds) for e in entries)))
        per_maze = []
        for e in entries:
            keep = [e.seeds.index(s) for s in common]
            points, value = seed_evals(e, "value")
            optimal = seed_evals(e, "optimal")[1]
            per_maze.append(scores(value[keep], optimal[keep], uniform[e.maze]))
        out[label] = (points, np.stack(per_maze, axis=1), common)
    return out


def suite_figures(curves: dict[str, tuple[np.ndarray, np.ndarray, list]], seed: int = 0) -> SuiteFigures:
    """The aggregates of every method (see the module), with their stratified intervals."""
    rng = np.random.Generator(np.random.PCG64(seed))
    made = []
    for label, (points, s, _) in curves.items():
        final = s[:, :, -1]
        estimates = {m: _estimate(final, m, rng) for m in METRICS}
        made.append(SuiteCurve(label, final.shape[0], estimates, _efficiency(points, s, rng), final))
    finals = {c.label: c.finals for c in made}
    bests = best_labels({k: v.mean(axis=1) if v.size else v for k, v in finals.items()}) or [made[0].label]
    improvement = {c.label: _improvement(finals[bests[0]], c.finals, rng) for c in made if c.label not in bests}
    runs = sorted({c.finals.shape[0] for c in made})
    mazes = made[0].finals.shape[1] if made else 0
    seeds = f"{mazes} mazes x {runs[0]} seeds" if len(runs) == 1 else f"{mazes} mazes x {runs[0]}-{runs[-1]} seeds"
    return SuiteFigures("suite", seeds, made, _profile(finals, rng), bests[0], improvement)


def statistic(name: str, x: np.ndarray) -> np.ndarray:
    """A metric of scores x (..., runs, mazes), over the last two axes, by rliable's definition."""
    if name == "IQM":
        flat = np.sort(x.reshape(*x.shape[:-2], -1), axis=-1)
        cut = flat.shape[-1] // 4
        return flat[..., cut : flat.shape[-1] - cut].mean(axis=-1)
    if name == "Median":
        return np.median(x.mean(axis=-2), axis=-1)
    if name == "Mean":
        return x.mean(axis=-2).mean(axis=-1)
    return 1.0 - np.minimum(x, 1.0).mean(axis=(-2, -1))  # the optimality gap


def stratified(x: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """`reps` stratified resamples of x (runs, mazes): runs drawn with replacement within each maze, (reps, runs,
    mazes)."""
    n, t = x.shape
    return x[rng.integers(0, n, size=(reps, n, t)), np.arange(t)]


def _estimate(final: np.ndarray, name: str, rng: np.random.Generator) -> Estimate:
    point = float(statistic(name, final))
    if final.shape[0] < 2:
        return Estimate(point, np.nan, np.nan)
    step = max(1, 4_000_000 // final.size)  # resamples at once: a few million scores
    draws = np.concatenate([statistic(name, stratified(final, rng, min(step, BOOT - i))) for i in range(0, BOOT, step)])
    lo, hi = np.quantile(draws, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    return Estimate(point, float(lo), float(hi))


def mean_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + P(X = Y) / 2 on each maze (columns of x and y, runs as rows), averaged over the mazes."""
    return float(np.mean([probability_of_improvement(x[:, j], y[:, j]) for j in range(x.shape[1])]))


def _improvement(x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> Estimate:
    point = mean_improvement(x, y)
    if x.shape[0] < 2 or y.shape[0] < 2:
        return Estimate(point, np.nan, np.nan)
    draws = np.empty(BOOT)
    step = max(1, 4_000_000 // (x.shape[0] * y.shape[0] * x.shape[1]))  # resamples at once: a few million pairs
    for start in range(0, BOOT, step):
        k = min(step, BOOT - start)
        bx, by = stratified(x, rng, k)[:, :, None, :], stratified(y, rng, k)[:, None, :, :]
        draws[start : start + k] = ((bx > by) + 0.5 * (bx == by)).mean(axis=(1, 2)).mean(axis=1)
    lo, hi = np.quantile(draws, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    return Estimate(point, float(lo), float(hi))


def _profile(finals: dict[str, np.ndarray], rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Band]]:
    every = np.concatenate([v.ravel() for v in finals.values()])
    lo, hi = float(every.min()), float(every.max())
    pad = 0.02 * (hi - lo + 1e-12)
    tau = np.linspace(lo - pad, hi + pad, 101)
    out = {}
    for label, x in finals.items():
        mean = (x.ravel()[:, None] > tau).mean(axis=0)
        if x.shape[0] < 2:
            out[label] = Band(tau, mean)
            continue
        boot = np.concatenate(
            [
                (stratified(x, rng, 100).reshape(100, -1)[:, :, None] > tau).mean(axis=1)
                for _ in range(CURVE_BOOT // 100)
            ]
        )
        lo_b, hi_b = np.quantile(boot, [(1 - LEVEL) / 2, (1 + LEVEL) / 2], axis=0)
        out[label] = Band(tau, mean, lo_b, hi_b)
    return tau, out


def _efficiency(points: np.ndarray, s: np.ndarray, rng: np.random.Generator) -> Band:
    """The IQM over runs and mazes at each evaluation point, with a stratified band (the same resample of runs at
    every point)."""
    curve = statistic("IQM", np.moveaxis(s, -1, 0))  # (points,)
    n, t, _ = s.shape
    if n < 2:
        return Band(points, curve)
    boot = []
    for _ in range(CURVE_BOOT // 100):
        idx = rng.integers(0, n, size=(100, n, t))
        boot.append(statistic("IQM", np.moveaxis(s[idx, np.arange(t)], -1, 1)))  # (100, points)
    lo, hi = np.quantile(np.concatenate(boot), [(1 - LEVEL) / 2, (1 + LEVEL) / 2], axis=0)
    return Band(points, curve, lo, hi)


def aggregate_rows(figures: SuiteFigures) -> list[dict[str, Any]]:
    """aggregates.csv: one row per method and metric (and P(best > method)), with its interval."""
    rows = []
    for c in figures.curves:
        mazes = c.finals.shape[1]
        for name, e in c.estimates.items():
            rows.append({"method": c.label, "metric": name, "estimate": e.point, "lo": e.lo, "hi": e.hi,
                         "mazes": mazes, "seeds": c.seeds})  # fmt: skip
        if c.label in figures.improvement:
            e = figures.improvement[c.label]
            rows.append({"method": c.label, "metric": f"P({figures.best} > method)", "estimate": e.point,
                         "lo": e.lo, "hi": e.hi, "mazes": mazes, "seeds": c.seeds})  # fmt: skip
    return rows
