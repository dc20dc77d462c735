"""Results folders -> what is comparable, the per maze and method summary, and the figures of `mwurl compare`."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli import signals
from mwurl_cli.analysis.stats import bootstrap_ci, final_window, iqm, mann_whitney, probability_of_improvement
from mwurl_cli.analysis.study import heatmaps, is_sweep, seed_measures, sensitivity, sweep_rows, views, write_sweep
from mwurl_cli.folder.integrity import EarlierFolder, FolderLock
from mwurl_cli.folder.results import POLICY_TABLE_CSV, RunData, load_run, write_summary
from mwurl_cli.methods import column_kinds, spec_of

#: Settings that must agree for two runs on the same maze to be compared.
MODEL_KEYS = ("dynamics", "rewards", "gamma", "max_steps")
#: Gap threshold of "episodes to 5%": the gap as a fraction of |optimal|.
NEAR = 0.05


@dataclass
class Entry:
    """One method on one maze from one results folder, under the label shown in tables and legends."""

    label: str
    method: str
    maze: str
    run: RunData
    seeds: list[int] = field(default_factory=list)


@dataclass
class Comparison:
    """What `compare` found: entries grouped by maze (in order), and notes on what was left out and why."""

    mazes: dict[str, list[Entry]]
    notes: list[str]


def collect(runs: list[RunData]) -> Comparison:
    """Group every (maze, method) of the runs by maze; keep what is comparable and say what was left out.

    Runs on the same maze must share its model (dynamics, rewards, gamma, max_steps); a later run that differs is
    left out for that maze. The same method in two folders gets the folder's name in its label. Seeds that did not
    finish every episode (an interrupted run) are left out of the statistics.
    """
    mazes: dict[str, list[Entry]] = {}
    model: dict[str, tuple[str, Any]] = {}
    notes: list[str] = []
    for run in [v for r in runs for v in (views(r) if is_sweep(r) else [r])]:  # a sweep: its points, see study
        pairs = dict.fromkeys(zip(run.evals["maze"].tolist(), run.evals["method"].tolist(), strict=True))
        for maze, method in pairs:
            signature = tuple(repr(run.config.get(k)) for k in MODEL_KEYS)
            first = model.setdefault(maze, (run.path.name, signature))
            if first[1] != signature:
                differs = [k for k, a, b in zip(MODEL_KEYS, first[1], signature, strict=True) if a != b]
                notes.append(
                    f"left out {method} on {maze} from {run.path}: its {', '.join(differs)} differ from {first[0]}'s"
                )
                continue
            entries = mazes.setdefault(maze, [])
            label = method if all(e.label != method for e in entries) else f"{method} [{run.path.name}]"
            entry = Entry(label, method, maze, run)
            total = int(run.config.get("episodes", 0))
            episodes = run.rows_of("episodes")
            for seed in sorted({s for m, z, s in run.rows_of("evals") if (m, z) == (method, maze)}):
                done = _count(episodes.get((method, maze, seed), ()))
                if done < total:
                    notes.append(
                        f"left out seed {seed} of {method} on {maze} from {run.path}: {done} of {total} episodes "
                        "(unfinished)"
                    )
                else:
                    entry.seeds.append(seed)
            if entry.seeds:
                entries.append(entry)
    for maze, entries in mazes.items():
        if len(entries) == 1 and not getattr(entries[0].run, "tuning", False):  # a sweep's point is alone
            notes.append(f"{maze}: only {entries[0].label} ran on it, so there is nothing to compare it with")
    return Comparison({m: e for m, e in mazes.items() if e}, notes)


def _count(rows: np.ndarray | slice | tuple) -> int:
    return rows.stop - rows.start if isinstance(rows, slice) else len(rows)


def seed_curves(entry: Entry, column: str = "return") -> np.ndarray:
    """Per-episode values (n_seeds, n_episodes) of one entry's finished seeds."""
    rows = entry.run.rows_of("episodes")
    return np.array([entry.run.episodes[column][rows[(entry.method, entry.maze, seed)]] for seed in entry.seeds])


def seed_evals(entry: Entry, column: str) -> tuple[np.ndarray, np.ndarray]:
    """Evaluation points (n_points,) and the exact `column` at each (n_seeds, n_points)."""
    ev, index = entry.run.evals, entry.run.rows_of("evals")
    rows = [index[(entry.method, entry.maze, seed)] for seed in entry.seeds]
    return ev["episode"][rows[-1]], np.array([ev[column][r] for r in rows])


def final_returns(entry: Entry) -> np.ndarray:
    """Each finished seed's mean return over the last tenth of its episodes, shape (n_seeds,)."""
    curves = seed_curves(entry)
    return curves[:, -final_window(curves.shape[1]) :].mean(axis=1)


def summarize(comparison: Comparison, seed: int = 0) -> list[dict[str, Any]]:
    """One row per maze and method: final return (mean, 95% bootstrap CI, IQM), exact value, optimal, gap, success,
    episodes until the gap is first within 5% of |optimal|, speed, and the test against the best final return."""
    rng = np.random.Generator(np.random.PCG64(seed))
    rows = []
    for maze, entries in comparison.mazes.items():
        finals = {e.label: final_returns(e) for e in entries}
        best = max(finals, key=lambda k: finals[k].mean())
        for e in entries:
            f = finals[e.label]
            points, gaps = seed_evals(e, "gap")
            _, values = seed_evals(e, "value")
            _, success = seed_evals(e, "success")
            _, optimal = seed_evals(e, "optimal")
            _, stationary = seed_evals(e, "stationary")
            _, behaviour = seed_evals(e, "behaviour_value")
            _, behaviour_se = seed_evals(e, "behaviour_se")
            opt = float(optimal[0, -1])
            reach = [
                points[np.argmax(g <= NEAR * abs(opt) + 1e-12)] if (g <= NEAR * abs(opt) + 1e-12).any() else math.inf
                for g in gaps
            ]
            lo, hi = bootstrap_ci(f, rng=rng)
            _, p = mann_whitney(f, finals[best]) if e.label != best else (math.nan, math.nan)
            steps, seconds, rate = _timing(e)
            rows.append(
                {
                    "maze": maze,
                    "method": e.label,
                    "seeds": len(e.seeds),
                    "episodes": int(points[-1]),
                    "final_return": float(f.mean()),
                    "final_return_lo": lo,
                    "final_return_hi": hi,
                    "final_return_iqm": float(iqm(f)),
                    "value": float(values[:, -1].mean()),
                    "optimal": opt,
                    "stationary": float(stationary[0, -1]),
                    "gap": float(gaps[:, -1].mean()),
                    "behaviour_value": float(behaviour[:, -1].mean()),
                    # the standard error of the mean over seeds; NaN when every seed's value is exact
                    "behaviour_se": float(np.sqrt(np.nansum(behaviour_se[:, -1] ** 2)) / len(e.seeds))
                    if np.isfinite(behaviour_se[:, -1]).any()
                    else math.nan,
                    "gap_vs_first": float(gaps[:, -1].mean() / gaps[:, 0].mean()) if gaps[:, 0].mean() > 0 else 0.0,
                    "success": float(success[:, -1].mean()),
                    "episodes_to_5pct": float(np.median(reach)),
                    "reached_5pct": int(np.isfinite(reach).sum()),
                    "steps_per_second": rate,
                    "wall_seconds": seconds,
                    "best": e.label == best,
                    "p_vs_best": p,
                    "prob_improvement_vs_best": probability_of_improvement(f, finals[best])
                    if e.label != best
                    else math.nan,
                }
            )
    return rows


def _timing(entry: Entry) -> tuple[float, float, float]:
    """Environment steps and compute seconds of an entry's finished seeds, from the manifest, and steps per second.

    The rate leaves out each task's first call, which compiles the kernels (or loads them from the cache), when the
    later calls ran steps; the seconds are all of them."""
    tasks = entry.run.manifest.get("tasks", {})
    steps = seconds = warm_steps = warm_seconds = 0.0
    for seed in entry.seeds:
        t = tasks.get(f"{entry.method}/{entry.maze}/seed {seed}", {})
        steps += float(t.get("steps", 0))
        seconds += float(t.get("seconds", 0))
        warm_steps += float(t.get("steps", 0)) - float(t.get("first_call_steps", 0))
        warm_seconds += float(t.get("seconds", 0)) - float(t.get("first_call_seconds", 0))
    if warm_steps > 0 and warm_seconds > 0:
        return steps, seconds, warm_steps / warm_seconds
    return steps, seconds, steps / seconds if seconds > 0 else math.nan


@dataclass
class Curve:
    """One method label on one maze as the figures draw it: plain arrays over its finished seeds."""

    label: str
    returns: np.ndarray  # (seeds, episodes): the maze's own return per episode
    points: np.ndarray  # (points,): the evaluation points
    value: np.ndarray  # (seeds, points): the exact value of the policy
    success: np.ndarray  # (seeds, points): its exact success probability
    behaviour: np.ndarray  # (seeds, points): the value of what the method does while learning
    finals: np.ndarray  # (seeds,): the mean return over the last tenth of the episodes
    policy: dict[str, np.ndarray] | None  # policies.csv rows of its first seed (None: the folder has none)
    policy_seed: int
    figures: list[tuple[Any, dict[str, np.ndarray]]]  # the method's own figures (FigureSpec) with their rows
    table: dict[str, np.ndarray] | None = None  # policy-table.csv rows of its first seed, where the model has them


@dataclass
class MazeFigures:
    """What the figures of one maze show."""

    maze: str
    maze_text: str | None
    optimal: float
    seeds: str  # "5 seeds", or "3-5 seeds"
    curves: list[Curve]


def figure_data(comparison: Comparison) -> list[MazeFigures]:
    """The comparison as plain data for `plots`, one entry per maze."""
    out = []
    for maze, entries in comparison.mazes.items():
        n = sorted({len(e.seeds) for e in entries})
        seeds = f"{n[0]} seeds" if len(n) == 1 else f"{n[0]}-{n[-1]} seeds"
        optimal = float(seed_evals(entries[0], "optimal")[1][0, -1])
        text = next((t for e in entries if (t := e.run.maze_text(maze))), None)
        out.append(MazeFigures(maze, text, optimal, seeds, [_curve(e) for e in entries]))
    return out


def _curve(e: Entry) -> Curve:
    points, value = seed_evals(e, "value")
    policy = None
    if "policies.csv" in e.run.extras and e.run.maze_text(e.maze):
        policy = _rows_of(e.run.extras["policies.csv"], e, [e.seeds[0]])
    figures = [
        (f, _rows_of(e.run.extras[f.log], e, e.seeds)) for f in spec_of(e.method).figures if f.log in e.run.extras
    ]
    table = None
    if POLICY_TABLE_CSV in e.run.extras:
        table = _rows_of(e.run.extras[POLICY_TABLE_CSV], e, [e.seeds[0]])
        table = table if len(table["state"]) else None
    return Curve(
        e.label,
        seed_curves(e),
        points,
        value,
        seed_evals(e, "success")[1],
        seed_evals(e, "behaviour_value")[1],
        final_returns(e),
        policy,
        e.seeds[0],
        figures,
        table,
    )


def _rows_of(table: dict[str, np.ndarray], entry: Entry, seeds: list[int]) -> dict[str, np.ndarray]:
    mask = (table["maze"] == entry.maze) & (table["method"] == entry.method) & np.isin(table["seed"], seeds)
    return {k: v[mask] for k, v in table.items()}


@dataclass
class CompareResult:
    """Where `compare` wrote its summary and figures, the rows it summarized, and what it left out."""

    out_dir: Path
    summary: Path
    figures: list[Path]
    rows: list[dict[str, Any]]
    notes: list[str]
    report: list[str] = field(default_factory=list)  # a sweep's selection: which point won, and by how much


def compare_runs(run_dirs: list[Path], out_dir: Path, fmt: str = "png", plots: bool = True) -> CompareResult:
    """Load results folders, summarize them into out_dir/summary.csv and draw out_dir/plots/; no CSV row changes."""
    from mwurl_cli.folder.audit import audit_folder

    notes, runs = [], []
    writes_into = [Path(d) for d in run_dirs if Path(d).resolve() == Path(out_dir).resolve()]
    with FolderLock(out_dir) if writes_into else nullcontext():
        for d in run_dirs:
            # Every row accounted for (the audit reads and hashes the files) while the values are parsed: the two
            # share this machine's cores (file reads, hashing and polars' parser run outside the GIL). A bad value
            # is named first, as when one came after the other.
            with ThreadPoolExecutor(1) as pool:  # leaving it waits for the audit, whatever load_run raised
                audit = pool.submit(
                    audit_folder, Path(d), values=False, runnable=False, locked_here=Path(d) in writes_into
                )
                runs.append(load_run(Path(d), column_kinds()))  # its values, each bad one named with its line
            try:
                audit.result()
            except EarlierFolder as e:
                notes.append(str(e))
            signals.check()  # between steps: a Ctrl-C stops the comparison here, never inside a callback
        comparison = collect(runs)
        comparison.notes[:0] = notes
        signals.check()
        return _summarize_into(comparison, out_dir, fmt, plots, [r for r in runs if is_sweep(r)])


def summarize_run(data: RunData) -> CompareResult:
    """The summary of a run just made, from its data in memory (`runner.RunResult.data`), into its folder: the
    same summary.csv as `compare_runs([folder], folder, plots=False)` writes, without reading the rows back."""
    with FolderLock(data.path):
        comparison = collect([data])
        signals.check()
        return _summarize_into(comparison, data.path, "png", False, [data] if is_sweep(data) else [])


def _summarize_into(
    comparison: Comparison, out_dir: Path, fmt: str, plots: bool, sweeps: list[RunData]
) -> CompareResult:
    rows = summarize(comparison)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = write_summary(out_dir, rows)
    figures: list[Path] = []
    report = []
    for run in sweeps:
        measures = seed_measures(run)
        table = sweep_rows(run, measures)
        write_sweep(out_dir, table, "" if len(sweeps) == 1 else run.path.name)
        report += run.manifest.get("report", [])
        if plots:
            from mwurl_cli.figures.plots import draw_sweep

            figures += draw_sweep(sensitivity(run, table, measures), heatmaps(run, table), out_dir / "plots", fmt)
    if plots:
        from mwurl_cli.figures.plots import draw_comparison

        # a sweep's tuning points are drawn by its sweep figures, not one comparison each
        drawn = {m: es for m, es in comparison.mazes.items() if not all(getattr(e.run, "tuning", False) for e in es)}
        figures += draw_comparison(figure_data(Comparison(drawn, [])), out_dir / "plots", fmt)
    return CompareResult(out_dir, summary, figures, rows, comparison.notes, report)
