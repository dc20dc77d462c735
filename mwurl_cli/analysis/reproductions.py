"""The measures the book's figures use, from a results folder's episodes.csv: a run's mean online return over a
range of episodes (Figures 6.3, 6.4) and the episodes it completed within a number of time steps (Example 6.5).
Each comes per task (method, maze and, in a sweep, point) as one number per seed, with the mean over seeds and
its standard error; docs/reproductions.md sets them beside the published ones."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mwurl_cli.folder.results import EPISODES_CSV, read_csv


@dataclass(frozen=True)
class Measure:
    """One number per seed of a task, and their mean and its standard error (sample sd / sqrt(seeds))."""

    per_seed: np.ndarray

    @property
    def mean(self) -> float:
        return float(self.per_seed.mean())

    @property
    def se(self) -> float:
        n = len(self.per_seed)
        return float(self.per_seed.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")

    @property
    def sd(self) -> float:
        return float(self.per_seed.std(ddof=1)) if len(self.per_seed) > 1 else float("nan")


def _tasks(run_dir: Path) -> dict[tuple, dict[int, dict[str, np.ndarray]]]:
    """episodes.csv by task (point, method, maze) and seed, each seed's rows in episode order."""
    table = read_csv(run_dir / EPISODES_CSV)
    points = table["point"] if "point" in table else np.zeros(len(table["episode"]), dtype=np.int64)
    order = np.lexsort((table["episode"], table["seed"], table["maze"], table["method"], points))
    tasks: dict[tuple, dict[int, dict[str, np.ndarray]]] = {}
    keys = np.stack([points[order].astype(str), table["method"][order], table["maze"][order]], axis=1)
    seeds = table["seed"][order]
    bounds = np.flatnonzero(np.any(keys[1:] != keys[:-1], axis=1) | (seeds[1:] != seeds[:-1])) + 1
    for lo, hi in zip(np.r_[0, bounds], np.r_[bounds, len(order)], strict=True):
        point, method, maze = keys[lo]
        rows = order[lo:hi]
        by_seed = tasks.setdefault((int(point), str(method), str(maze)), {})
        by_seed[int(seeds[lo])] = {"return": table["return"][rows], "steps": table["steps"][rows]}
    return tasks


def online_return(run_dir: Path, first: int, last: int) -> dict[tuple, Measure]:
    """Each seed's mean return (the maze's reward, while learning) over episodes first .. last - 1."""
    return {
        key: Measure(np.array([seed["return"][first:last].mean() for seed in seeds.values()]))
        for key, seeds in _tasks(run_dir).items()
    }


def episodes_within(run_dir: Path, steps: int) -> dict[tuple, Measure]:
    """Each seed's count of episodes completed within its first `steps` time steps (all its episodes counted, so a
    run must be long enough to pass `steps`: a shorter one is refused)."""
    out = {}
    for key, seeds in _tasks(run_dir).items():
        counts = []
        for seed, rows in seeds.items():
            total = np.cumsum(rows["steps"])
            if total[-1] < steps:
                raise ValueError(f"{key} seed {seed}: {total[-1]} steps in all, fewer than {steps}")
            counts.append(int(np.searchsorted(total, steps, side="right")))
        out[key] = Measure(np.array(counts, dtype=float))
    return out


@dataclass(frozen=True)
class Claim:
    """A published number (or a statement of the book's text) and mwurl's, with the tolerance it is held to.

    `spread`: "se" when the published number is itself a mean over many runs (the tolerance is 3 standard errors
    of mwurl's mean, plus `reading`, the precision to which a number is read off the published figure), "sd" when
    it is one run (one run of mwurl's lies within 3 of its seeds' standard deviations), "exact" for a value
    computed without sampling (the tolerance is `reading`, the published number's own rounding)."""

    what: str
    published: float
    mwurl: float
    spread: float
    kind: str
    reading: float
    seeds: int

    @property
    def tolerance(self) -> float:
        return (0.0 if self.kind == "exact" else 3 * self.spread) + self.reading

    @property
    def holds(self) -> bool:
        return abs(self.mwurl - self.published) <= self.tolerance


def claim(what: str, published: float, m: Measure, kind: str, reading: float) -> Claim:
    """A claim about a sampled measure: its spread is the standard error (kind "se") or deviation ("sd")."""
    return Claim(what, published, m.mean, m.se if kind == "se" else m.sd, kind, reading, len(m.per_seed))


@dataclass(frozen=True)
class Order:
    """A statement of the book's text comparing two measures: `better` above `worse` by more than 3 standard
    errors of their difference ("better"), or the two within 3 of them ("same")."""

    what: str
    better: Measure
    worse: Measure
    kind: str = "better"

    @property
    def difference(self) -> float:
        return self.better.mean - self.worse.mean

    @property
    def tolerance(self) -> float:
        return 3 * float(np.hypot(self.better.se, self.worse.se))

    @property
    def holds(self) -> bool:
        if self.kind == "same":
            return abs(self.difference) <= self.tolerance
        return self.difference > self.tolerance
