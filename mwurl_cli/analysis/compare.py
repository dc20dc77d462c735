"""`mwurl compare`: results folders checked and read, their per maze and method summary (summary.csv, the table), a
sweep's tables, and the data of the figures."""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli import signals
from mwurl_cli.analysis.comparable import (
    Comparison,
    Entry,
    best_labels,
    collect,
    final_returns,
    final_values,
    seed_evals,
)
from mwurl_cli.analysis.figure_data import figure_data
from mwurl_cli.analysis.reproductions import Measured, measure_claims
from mwurl_cli.analysis.stats import bootstrap_ci, iqm, mann_whitney, probability_of_improvement
from mwurl_cli.analysis.study import heatmaps, is_sweep, seed_measures, sensitivity, sweep_rows, write_sweep
from mwurl_cli.folder.csvs import write_summary, write_table
from mwurl_cli.folder.lock import FolderLock
from mwurl_cli.folder.manifest import EarlierFolder
from mwurl_cli.folder.results import RunData, load_run, tasks_of
from mwurl_cli.methods import column_kinds

#: Gap threshold of "episodes to 5%": the gap as a fraction of |optimal|.
NEAR = 0.05


def summarize(comparison: Comparison, seed: int = 0) -> list[dict[str, Any]]:
    """One row per maze and method: final return (mean, 95% bootstrap CI, IQM), exact value, optimal, gap, success,
    episodes until the gap is first within 5% of |optimal|, speed, and the test against the best (see
    `comparable.best_labels`: the highest mean final exact value of the deployed policy)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    rows = []
    for maze, entries in comparison.mazes.items():
        values = {e.label: final_values(e) for e in entries}
        bests = best_labels(values)
        rows += [_row(maze, e, values, bests, rng) for e in entries]
    return rows


def _row(maze: str, e: Entry, values: dict[str, np.ndarray], bests: list[str], rng: np.random.Generator) -> dict:
    """One method's line of the summary (see `summarize`). Best: see `best_labels`; a method that is not best is
    compared, seed by seed on the same final exact values, with the first best in the table's order."""
    f = final_returns(e)
    versus = values[bests[0]] if bests and e.label not in bests else None
    points, gaps = seed_evals(e, "gap")
    _, deployed = seed_evals(e, "value")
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
    _, p = mann_whitney(values[e.label], versus) if versus is not None else (math.nan, math.nan)
    steps, seconds, rate = _timing(e)
    return {
        "maze": maze,
        "method": e.label,
        "seeds": len(e.seeds),
        "episodes": int(points[-1]),
        "final_return": float(f.mean()),
        "final_return_lo": lo,
        "final_return_hi": hi,
        "final_return_iqm": float(iqm(f)),
        "value": float(deployed[:, -1].mean()),
        # the share of seeds whose deployed policy reaches no goal within max_steps (it loops): their
        # value is the time limit's, which is why a mean deployed value can lie far below the optimum
        "no_goal": float((success[:, -1] <= 0.0).mean()),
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
        "best": e.label in bests,
        "p_vs_best": p,
        "prob_improvement_vs_best": probability_of_improvement(values[e.label], versus)
        if versus is not None
        else math.nan,
    }


def _timing(entry: Entry) -> tuple[float, float, float]:
    """Environment steps and compute seconds of an entry's finished seeds, from the manifest, and steps per second.
    The seconds are the tasks' own (kernels); numba's compiling is left out of them (see `run.task_loop`)."""
    tasks = entry.run.tasks
    records = [tasks.get(f"{entry.method}/{entry.maze}/seed {s}") for s in entry.seeds]
    steps = sum(r.steps for r in records if r is not None)
    seconds = sum(r.seconds for r in records if r is not None)
    return steps, seconds, steps / seconds if seconds > 0 else math.nan


@dataclass
class CompareResult:
    """Where `compare` wrote its summary, the rows it summarized, what it left out, and the figures' data (plain
    data for `figures`, computed only where figures were asked for)."""

    out_dir: Path
    summary: Path
    rows: list[dict[str, Any]]
    notes: list[str]
    report: list[str] = field(default_factory=list)  # a sweep's selection: which point won, and by how much
    mazes: list[Any] = field(default_factory=list)  # figure_data.MazeFigures, one per maze
    sweeps: list[tuple[list[Any], list[Any]]] = field(default_factory=list)  # per sweep: (panels, heatmaps)
    claims: list[Measured] = field(default_factory=list)  # the folders' claims, each beside mwurl's number
    figures: list[Path] = field(default_factory=list)  # the files the figures were drawn into
    suite: Any = None  # suite.SuiteFigures: the aggregates across the mazes of a suite (None: not a suite)
    suite_rows: list[dict[str, Any]] = field(default_factory=list)  # aggregates.csv's rows


def compare_runs(
    run_dirs: list[Path],
    out_dir: Path | Callable[[], Path],
    figures: bool = True,
    audit: bool = True,
    per_maze: bool = False,
) -> CompareResult:
    """Load results folders (each checked as `mwurl check` checks it), summarize them into out_dir/summary.csv and,
    with `figures`, compute what the figures draw; no CSV row changes. `out_dir` may be a function that makes the
    folder: it is called only once every folder was read, so a refused comparison leaves nothing behind.

    `audit=False` is for the run that has just written the one folder and accounted for every row as it went: its
    values are read (each bad one named with its line) but its rows are not hashed again, which at 100,000 tasks
    saves the run 6 s and the memory of reading twice at once. A suite (a folder whose config says suite) is
    aggregated across its mazes too (`analysis.suite`); its per-maze figures' data only with `per_maze`."""
    notes, runs = [], []
    into = out_dir if isinstance(out_dir, Path) else None
    writes_into = [Path(d) for d in run_dirs if into is not None and Path(d).resolve() == into.resolve()]
    with FolderLock(into) if writes_into else nullcontext():
        for d in run_dirs:
            runs.append(_read_folder(Path(d), audit, Path(d) in writes_into, notes))
            signals.check()  # between steps: a Ctrl-C stops the comparison here, never inside a callback
        comparison = collect(runs)
        comparison.notes[:0] = notes
        signals.check()
        target = into if into is not None else out_dir()
        suite = any(r.config.get("suite") for r in runs)
        result = _summarize_into(comparison, target, figures, [r for r in runs if is_sweep(r)], (suite, per_maze))
        result.claims = [m for r in runs for m in measure_claims(r, r.config.get("claims") or [])]
        return result


def _read_folder(run_dir: Path, audit: bool, locked_here: bool, notes: list[str]) -> RunData:
    """One folder's values, with (`audit`) every row accounted for as `mwurl check` does."""
    from mwurl_cli.folder.audit import audit_folder

    if not audit:
        return load_run(run_dir, column_kinds())
    # The audit reads and hashes the files while the values are parsed: the two share this machine's cores (file
    # reads, hashing and polars' parser run outside the GIL). A bad value is named first, as when one came after
    # the other.
    with ThreadPoolExecutor(1) as pool:  # leaving it waits for the audit, whatever load_run raised
        audited = pool.submit(audit_folder, run_dir, values=False, runnable=False, locked_here=locked_here)
        run = load_run(run_dir, column_kinds(), tasks={})  # its values, each bad one named with its line
    try:
        run.tasks = audited.result().records  # the finished tasks' records, read once, by the audit
    except EarlierFolder as e:
        notes.append(str(e))
        run.tasks = tasks_of(run.path, run.manifest)
    return run


def _summarize_into(
    comparison: Comparison, out_dir: Path, figures: bool, sweeps: list[RunData], suite: tuple[bool, bool]
) -> CompareResult:
    rows = summarize(comparison)
    out_dir.mkdir(parents=True, exist_ok=True)
    aggregated = _suite_into(comparison, out_dir, rows) if suite[0] else None
    result = CompareResult(out_dir, write_summary(out_dir, rows), rows, comparison.notes)
    if aggregated is not None:
        result.suite, result.suite_rows = aggregated
    for run in sweeps:
        measures = seed_measures(run)
        table = sweep_rows(run, measures)
        write_sweep(out_dir, table, "" if len(sweeps) == 1 else run.path.name)
        result.report += run.manifest.get("report", [])
        if figures:
            result.sweeps.append((sensitivity(run, table, measures), heatmaps(run, table)))
    if figures and (not suite[0] or suite[1]):
        # a sweep's tuning points are drawn by its sweep figures, not one comparison each
        drawn = {m: es for m, es in comparison.mazes.items() if not all(getattr(e.run, "tuning", False) for e in es)}
        result.mazes = figure_data(Comparison(drawn, []))
    return result


def _suite_into(comparison: Comparison, out_dir: Path, rows: list[dict[str, Any]]) -> tuple[Any, list[dict]]:
    """A suite's aggregates across its mazes (aggregates.csv), every run's normalized score at every evaluation
    point (scores.csv), and each summary row's final mean score and the uniform policy's value."""
    from mwurl_cli.analysis.suite import aggregate_rows, suite_figures, suite_scores, uniform_values

    uniform = uniform_values(comparison)
    curves = suite_scores(comparison, uniform)
    figures = suite_figures(curves)
    mazes = list(comparison.mazes)
    for r in rows:
        s = curves[r["method"]][1]
        r["uniform"] = uniform[r["maze"]]
        r["score"] = float(s[:, mazes.index(r["maze"]), -1].mean())
    table = aggregate_rows(figures)
    write_table(out_dir / "aggregates.csv", table)
    scored = [
        {"maze": maze, "method": label, "seed": seed, "episode": int(x), "score": float(s[k, j, i])}
        for label, (points, s, seeds) in curves.items()
        for j, maze in enumerate(mazes)
        for k, seed in enumerate(seeds)
        for i, x in enumerate(points)
    ]
    write_table(out_dir / "scores.csv", scored)
    return figures, table
