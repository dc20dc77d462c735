"""mwurl's aggregates across a suite's mazes against rliable's own functions, on the same score arrays.

Give it a suite's comparison folder (the one `mwurl compare` of a suite wrote: scores.csv, aggregates.csv and
plots/suite-reliability.csv). It rebuilds each method's final normalized scores (runs x mazes) from scores.csv,
computes with rliable the median, IQM, mean and optimality gap with their stratified bootstrap intervals, the
probability of improvement of the best method over each other one, the performance profile and the IQM at each
evaluation point, and prints them beside mwurl's, with the largest differences. Point estimates must be equal; an
interval differs by bootstrap noise, which the script measures by running rliable twice with two seeds.

It needs rliable, which mwurl does not (run it in an environment of its own, without mwurl):

    python -m venv /tmp/rliable && /tmp/rliable/bin/pip install rliable 'pandas<3'
    /tmp/rliable/bin/python benchmarks/rliable_parity.py FOLDER [--reps 50000]
"""

from __future__ import annotations

import argparse
import csv
import sys
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np

warnings.filterwarnings("ignore", category=FutureWarning)  # arch's note on its random_state argument

METRICS = ("Median", "IQM", "Mean", "Optimality gap")


def read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def score_arrays(folder: Path) -> tuple[dict[str, np.ndarray], list[int]]:
    """Per method, its scores (runs, mazes, points) from scores.csv, mazes and seeds in their order there."""
    cells: dict[str, dict[tuple[str, int], dict[int, float]]] = defaultdict(lambda: defaultdict(dict))
    mazes: dict[str, None] = {}
    for r in read(folder / "scores.csv"):
        mazes.setdefault(r["maze"])
        cells[r["method"]][(r["maze"], int(r["seed"]))][int(r["episode"])] = float(r["score"])
    out, points = {}, []
    for method, by in cells.items():
        seeds = sorted({s for _, s in by})
        points = sorted(next(iter(by.values())))
        out[method] = np.array([[[by[(m, s)][p] for p in points] for m in mazes] for s in seeds])
    return out, points


def mwurl_numbers(folder: Path) -> tuple[dict[tuple[str, str], tuple[float, float, float]], dict, dict]:
    """aggregates.csv's (metric, method) -> (estimate, lo, hi); the profile and the IQM curve from the figure's CSV."""
    aggregates = {(r["metric"], r["method"]): tuple(float(r[k]) for k in ("estimate", "lo", "hi"))
                  for r in read(folder / "aggregates.csv")}  # fmt: skip
    profile: dict[str, list[tuple[float, ...]]] = defaultdict(list)
    efficiency: dict[str, list[tuple[float, ...]]] = defaultdict(list)
    for r in read(folder / "plots" / "suite-reliability.csv"):
        row = tuple(float(r[k]) if r[k] else np.nan for k in ("x", "y", "lo", "hi"))
        if r["panel"] == "performance profile":
            profile[r["method"]].append(row)
        elif r["panel"].startswith("sample efficiency"):
            efficiency[r["method"]].append(row)
    return aggregates, profile, efficiency


def rliable_numbers(scores: dict[str, np.ndarray], best: str, taus: np.ndarray, reps: int, seed: int):
    from rliable import library as rly
    from rliable import metrics

    final = {m: s[:, :, -1] for m, s in scores.items()}

    def aggregate(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_median(x), metrics.aggregate_iqm(x), metrics.aggregate_mean(x),
                         metrics.aggregate_optimality_gap(x)])  # fmt: skip

    points, intervals = rly.get_interval_estimates(
        final, aggregate, reps=reps, random_state=np.random.RandomState(seed)
    )
    pairs = {m: (final[best], final[m]) for m in final if m != best}
    better, better_ci = rly.get_interval_estimates(
        pairs, metrics.probability_of_improvement, reps=max(2000, reps // 25), random_state=np.random.RandomState(seed)
    )
    profiles, profile_cis = rly.create_performance_profile(final, taus, reps=2000)
    curves = rly.get_interval_estimates(
        {m: s for m, s in scores.items()},
        lambda s: np.array([metrics.aggregate_iqm(s[:, :, i]) for i in range(s.shape[2])]),
        reps=2000,
        random_state=np.random.RandomState(seed),
    )
    return (points, intervals), (better, better_ci), (profiles, profile_cis), curves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--reps", type=int, default=50_000)
    args = parser.parse_args()
    try:
        import rliable  # noqa: F401
    except ImportError:
        sys.exit("rliable is not installed: python -m venv /tmp/rliable && /tmp/rliable/bin/pip install rliable")
    scores, _ = score_arrays(args.folder)
    ours, profile, efficiency = mwurl_numbers(args.folder)
    best = next(k[0][2:].split(" > ")[0] for k in ours if k[0].startswith("P("))
    taus = np.array([row[0] for row in next(iter(profile.values()))])
    first = rliable_numbers(scores, best, taus, args.reps, 0)
    second = rliable_numbers(scores, best, taus, args.reps, 1)
    shape = next(iter(scores.values())).shape
    print(f"{args.folder}: {len(scores)} methods, {shape[1]} mazes x {shape[0]} runs, {shape[2]} evaluation points")
    print(f"{'metric':<16}{'method':<24}{'mwurl':>30}{'rliable':>30}{'|point diff|':>14}")
    worst_point, worst_ci, noise = 0.0, 0.0, 0.0
    (points, cis), cis2 = first[0], second[0][1]
    for m in scores:
        for i, metric in enumerate(METRICS):
            e, lo, hi = ours[(metric, m)]
            r, (rlo, rhi) = points[m][i], cis[m][:, i]
            worst_point, worst_ci = max(worst_point, abs(e - r)), max(worst_ci, abs(lo - rlo), abs(hi - rhi))
            noise = max(noise, abs(rlo - cis2[m][0, i]), abs(rhi - cis2[m][1, i]))
            shown = f"{e:>10.6f} [{lo:.4f}, {hi:.4f}]{r:>10.6f} [{rlo:.4f}, {rhi:.4f}]"
            print(f"{metric:<16}{m:<24}{shown}{abs(e - r):>14.2e}")
    (better, better_ci), better_ci2 = first[1], second[1][1]
    for m in better:
        e, lo, hi = ours[(f"P({best} > method)", m)]
        r, (rlo, rhi) = better[m], better_ci[m][:, 0] if better_ci[m].ndim > 1 else better_ci[m]
        worst_point, worst_ci = max(worst_point, abs(e - r)), max(worst_ci, abs(lo - rlo), abs(hi - rhi))
        noise = max(noise, abs(rlo - np.ravel(better_ci2[m])[0]), abs(rhi - np.ravel(better_ci2[m])[1]))
        print(f"{'P(best >)':<16}{m:<24}{e:>10.6f} [{lo:.4f}, {hi:.4f}]{float(r):>10.6f} [{rlo:.4f}, {rhi:.4f}]"
              f"{abs(e - float(r)):>14.2e}")  # fmt: skip
    (profiles, _), curves = first[2], first[3]
    profile_diff = max(np.max(np.abs(np.array([row[1] for row in profile[m]]) - profiles[m])) for m in scores)
    curve_diff = max(np.max(np.abs(np.array([row[1] for row in efficiency[m]]) - curves[0][m])) for m in scores)
    print(f"largest point difference (median, IQM, mean, gap, P(best >)): {worst_point:.2e}")
    print(f"performance profile, largest difference at the {len(taus)} thresholds: {profile_diff:.2e}")
    print(f"IQM at each evaluation point, largest difference: {curve_diff:.2e}")
    print(f"interval endpoints: mwurl (2,000 resamples) against rliable ({args.reps:,}): at most {worst_ci:.4f}; "
          f"rliable against itself with another seed: at most {noise:.4f}")  # fmt: skip


if __name__ == "__main__":
    main()
