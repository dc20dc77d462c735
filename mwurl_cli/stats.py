"""Across-seed statistics of a run: the per maze and method summary of final performance."""

from __future__ import annotations

import numpy as np

SUMMARY_COLUMNS = ("maze", "method", "seeds", "episodes", "final_return", "value", "optimal", "gap",
                   "gap_vs_first", "success")


def final_window(episodes: int) -> int:
    """Episodes averaged for the final return: the last tenth of the run (at least one)."""
    return max(1, episodes // 10)


def summarize_run(episodes: dict[str, np.ndarray], evals: dict[str, np.ndarray]) -> list[dict[str, object]]:
    """One row per (maze, method): means over seeds of the final return and of the last exact evaluation.

    `episodes` and `evals` are column arrays as loaded by `results.read_csv`. `gap_vs_first` is the mean last gap
    divided by the mean first gap (0 when the first gap is 0).
    """
    rows = []
    pairs = dict.fromkeys(zip(evals["maze"].tolist(), evals["method"].tolist(), strict=True))
    for maze, method in pairs:
        e_mask = (episodes["maze"] == maze) & (episodes["method"] == method)
        v_mask = (evals["maze"] == maze) & (evals["method"] == method)
        seeds = np.unique(evals["seed"][v_mask])
        n_episodes = int(episodes["episode"][e_mask].max()) + 1 if e_mask.any() else 0
        window = final_window(n_episodes)
        final, first, last = [], [], []
        for k in seeds:
            ep = e_mask & (episodes["seed"] == k)
            late = ep & (episodes["episode"] >= n_episodes - window)
            final.append(episodes["return"][late].mean() if late.any() else np.nan)
            ev = np.flatnonzero(v_mask & (evals["seed"] == k))
            order = ev[np.argsort(evals["episode"][ev], kind="stable")]
            first.append(order[0])
            last.append(order[-1])
        first_gap = float(np.mean(evals["gap"][first]))
        last_gap = float(np.mean(evals["gap"][last]))
        rows.append({
            "maze": maze, "method": method, "seeds": len(seeds), "episodes": n_episodes,
            "final_return": float(np.mean(final)),
            "value": float(np.mean(evals["value"][last])),
            "optimal": float(np.mean(evals["optimal"][last])),
            "gap": last_gap,
            "gap_vs_first": last_gap / first_gap if first_gap > 0 else 0.0,
            "success": float(np.mean(evals["success"][last])),
        })
    return rows
