"""Results folders -> what is comparable: every (maze, method) of the runs grouped by maze, and each entry's rows."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mwurl_cli.analysis.stats import final_window
from mwurl_cli.analysis.study import is_sweep, views
from mwurl_cli.folder.results import RunData

#: Settings that must agree for two runs on the same maze to be compared.
MODEL_KEYS = ("dynamics", "rewards", "gamma", "max_steps")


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
    left out for that maze. A method that is in two folders is labelled with each folder's letter (see
    `folder_tags`). Seeds that did not finish every episode (an interrupted run) are left out of the statistics.
    """
    mazes: dict[str, list[Entry]] = {}
    model: dict[str, tuple[str, Any]] = {}
    tags, repeated, notes = folder_tags(runs)
    for run, tag in [(v, tags[i]) for i, r in enumerate(runs) for v in (views(r) if is_sweep(r) else [r])]:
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
            label = f"{method} [{tag}]" if method in repeated else method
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


def folder_tags(runs: list[RunData]) -> tuple[list[str], set[str], list[str]]:
    """Short labels for compared folders: a letter each (A, B, ...) in the order given, the methods that are in more
    than one folder (their entries are labelled `method [A]`, `method [B]`), and a note keying the letters to the
    folders where there are such methods."""
    methods = [set(r.evals["method"].tolist()) for r in runs]
    repeated = {m for i, ms in enumerate(methods) for m in ms if any(m in o for o in methods[i + 1 :])}
    tags = [chr(ord("A") + i) if i < 26 else f"F{i + 1}" for i in range(len(runs))]
    key = "folders: " + "; ".join(f"{t} = {r.path}" for t, r in zip(tags, runs, strict=True))
    return tags, repeated, [key] if repeated else []


def _count(rows: np.ndarray | slice | tuple) -> int:
    return rows.stop - rows.start if isinstance(rows, slice) else len(rows)


def seed_curves(entry: Entry, column: str = "return") -> np.ndarray:
    """Per-episode values (n_seeds, n_episodes) of one entry's finished seeds."""
    rows = entry.run.rows_of("episodes")
    return _stacked(entry.run.episodes[column], [rows[(entry.method, entry.maze, seed)] for seed in entry.seeds])


def seed_evals(entry: Entry, column: str) -> tuple[np.ndarray, np.ndarray]:
    """Evaluation points (n_points,) and the exact `column` at each (n_seeds, n_points)."""
    ev, index = entry.run.evals, entry.run.rows_of("evals")
    rows = [index[(entry.method, entry.maze, seed)] for seed in entry.seeds]
    return ev["episode"][rows[-1]], _stacked(ev[column], rows)


def _stacked(values: np.ndarray, rows: list) -> np.ndarray:
    """values[rows[0]], values[rows[1]], ... as the rows of one array, filled in place (100,000 seeds: no list of
    100,000 views beside it); a ragged set of rows raises ValueError, as np.array of them does."""
    if not rows:
        return np.zeros((0, 0), values.dtype)
    width = len(values[rows[0]])
    out = np.empty((len(rows), width), values.dtype)
    for i, r in enumerate(rows):
        row = values[r]
        if len(row) != width:  # not broadcast: a seed with fewer rows is an error, never a repeated value
            raise ValueError(f"rows of {width} and {len(row)} values do not stack")
        out[i] = row
    return out


def final_returns(entry: Entry) -> np.ndarray:
    """Each finished seed's mean return over the last tenth of its episodes, shape (n_seeds,)."""
    curves = seed_curves(entry)
    return curves[:, -final_window(curves.shape[1]) :].mean(axis=1)


#: Mean final exact values this close (relative to max(1, |highest|)) are the same value: every one of them is best.
BEST_ROUNDING = 1e-9


def final_values(entry: Entry) -> np.ndarray:
    """Each finished seed's exact value of the policy it deploys at the end, shape (n_seeds,)."""
    return seed_evals(entry, "value")[1][:, -1]


def best_labels(values: dict[str, np.ndarray]) -> list[str]:
    """The best methods of one maze, by mwurl's one definition: the highest mean final exact value of the deployed
    policy, every method within rounding of it (BEST_ROUNDING) best too, in the order given; no tie is broken. One
    method alone is the best of nothing: []."""
    if len(values) < 2:
        return []
    means = {label: float(v.mean()) for label, v in values.items()}
    top = max(means.values())
    return [label for label, m in means.items() if top - m <= BEST_ROUNDING * max(1.0, abs(top))]
