"""A config's claims (`config.claims`) measured on its results folder: each published number beside mwurl's, with
the rule it is held to and whether it holds (`measure_claims`, what `mwurl compare` and the report print).

The measures are those the book's figures use, from the folder's own files: a run's mean online return over a
range of episodes (Figures 6.3, 6.4), the episodes it completed within a number of time steps (Example 6.5), an
exact value at the last evaluation point (of the deployed policy, the optimum or the uniform random policy), and
the rows of a method's log with one column above another (a bound). Each comes as one number per seed, with the
mean over seeds and its standard error, or as one exact number."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.results import RunData, task_rows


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


@dataclass(frozen=True)
class Measured:
    """One claim of a config beside mwurl's number: `value` (the mean over seeds, or the exact number, or for an
    ordering the difference), its `spread` (the standard error, or a seed's standard deviation; 0 when exact), the
    tolerance its rule gives, and whether it holds. `note` says why a claim could not be measured (its method was
    not run, say); it then neither holds nor fails."""

    claim: dict[str, Any]
    value: float
    spread: float
    seeds: int
    tolerance: float
    holds: bool | None
    rule: str
    note: str = ""

    @property
    def published(self) -> str:
        c = self.claim
        if "than" in c:
            other = c["than"]["method"] + "".join(f" {k} {v}" for k, v in c["than"].get("at", {}).items())
            return f"{'above' if c.get('holds', 'above') == 'above' else 'as'} {other}"
        return f"{c['published']:g}"


def measure_claims(run: RunData, claims: list[dict[str, Any]]) -> list[Measured]:
    """Every claim measured on the run's data (see the module); a claim on a method, maze or point the folder
    does not hold is noted, not failed."""
    return [_measured(run, c) for c in claims]


def _measured(run: RunData, c: dict[str, Any]) -> Measured:
    try:
        this = _measure(run, c, c)
        if "than" in c:
            other = _measure(run, {**c, "maze": c["maze"], **c["than"]}, c)
            return ordered(c, this, other)
    except _NotThere as e:
        return Measured(c, math.nan, math.nan, 0, math.nan, None, "", str(e))
    return held_to(c, this)


class _NotThere(Exception):
    """What a claim measures is not in the folder (a method left out with --method, a point not run)."""


def held_to(c: dict[str, Any], m: Measure | float) -> Measured:
    """A claim of a published number: mwurl's within k standard errors of its mean (or k standard deviations of one
    seed), plus the figure's reading; an exact number within the published rounding."""
    t = c.get("tolerance", {"se": 3})
    read = float(t.get("read", 0.0))
    if isinstance(m, float) or "exact" in t:
        value = m if isinstance(m, float) else m.mean
        tol = float(t.get("exact", 0.0)) + read
        return Measured(
            c,
            value,
            0.0,
            0 if isinstance(m, float) else len(m.per_seed),
            tol,
            abs(value - c["published"]) <= tol + 1e-12,
            f"exact: within {tol:g}",
        )
    k, kind = (float(t["se"]), "SE") if "se" in t else (float(t["sd"]), "SD")
    spread = m.se if kind == "SE" else m.sd
    tol = k * spread + read
    rule = f"within {tol:.3g} = {k:g} {kind} ({spread:.3g})" + (f" + {read:g} read" if read else "")
    return Measured(c, m.mean, spread, len(m.per_seed), tol, abs(m.mean - c["published"]) <= tol, rule)


def ordered(c: dict[str, Any], a: Measure | float, b: Measure | float) -> Measured:
    """An ordering claim: the difference of the two measures' means, held to k standard errors of it (the two
    measures' standard errors combined; 0 for an exact number)."""
    ma, mb = (m if isinstance(m, Measure) else Measure(np.array([m])) for m in (a, b))
    k = float(c.get("tolerance", {"se": 3})["se"])
    se = float(np.hypot(*(m.se if math.isfinite(m.se) else 0.0 for m in (ma, mb))))
    difference, tol = ma.mean - mb.mean, k * se
    above = c.get("holds", "above") == "above"
    holds = difference > tol if above else abs(difference) <= tol
    rule = f"difference {'above' if above else 'within'} {tol:.3g} ({k:g} SE)"
    return Measured(c, difference, se, len(ma.per_seed), tol, holds, rule)


def _measure(run: RunData, target: dict[str, Any], c: dict[str, Any]) -> Measure | float:
    """The claim's measure of one method (at one point) on one maze: one number per seed, or an exact one."""
    point = _point(run, target)
    key = (target["method"], target["maze"]) if point is None else (point, target["method"], target["maze"])
    measure = c["measure"]
    if measure == "rows_above":
        return _rows_above(run, c, key)
    if measure == "value" and c.get("of", "deployed") != "deployed":
        return _exact_value(run, c, key)
    table = run.evals if measure == "value" else run.episodes
    seeds = _seeds(table, key)
    if measure == "value":
        return Measure(np.array([table["value"][rows][-1] for rows in seeds.values()]))
    if measure == "online_return":
        first, last = c["episodes"]
        return Measure(np.array([_window(table["return"][rows], first, last, key) for rows in seeds.values()]))
    return Measure(np.array([_within(table["steps"][rows], c["steps"], key) for rows in seeds.values()], float))


def _seeds(table: dict[str, np.ndarray], key: tuple) -> dict[int, Any]:
    names = ("method", "maze", "seed") if len(key) == 2 else ("point", "method", "maze", "seed")
    found = {k[-1]: rows for k, rows in task_rows(table, names).items() if k[:-1] == key}
    if not found:
        raise _NotThere(f"{'/'.join(map(str, key))} is not in the folder")
    return dict(sorted(found.items()))


def _window(returns: np.ndarray, first: int, last: int, key: tuple) -> float:
    if len(returns) < last:
        raise MwurlError(f"claim on {'/'.join(map(str, key))}: {len(returns)} episodes, fewer than {last}")
    return float(returns[first:last].mean())


def _within(steps: np.ndarray, limit: int, key: tuple) -> int:
    total = np.cumsum(steps)
    if total[-1] < limit:
        raise MwurlError(f"claim on {'/'.join(map(str, key))}: {total[-1]} steps in all, fewer than {limit}")
    return int(np.searchsorted(total, limit, side="right"))


def _rows_above(run: RunData, c: dict[str, Any], key: tuple) -> float:
    if c["file"] not in run.extras:
        raise _NotThere(f"{c['file']} is not in the folder")
    table = run.extras[c["file"]]
    mask = (table["method"] == key[-2]) & (table["maze"] == key[-1])
    if len(key) == 3:
        mask &= table["point"] == key[0]
    if not mask.any():
        raise _NotThere(f"{c['file']} has no rows of {'/'.join(map(str, key))}")
    return float((table[c["column"]][mask] > table[c["bound"]][mask]).sum())


def _exact_value(run: RunData, c: dict[str, Any], key: tuple) -> float:
    """The optimum from the start (evals.csv's, the same for every seed), or the uniform random policy's exact value
    on the folder's own copy of the maze under the run's dynamics, rewards, gamma and horizon."""
    if c["of"] == "optimal":
        rows = next(iter(_seeds(run.evals, key).values()))
        return float(run.evals["optimal"][rows][-1])
    from mwurl_cli.config.plan import load_run_config, prepare_mdp
    from mwurl_cli.model.mdp import evaluate_policy, uniform_policy

    config = load_run_config(run.path)
    maze = next((m for m in config.mazes if m.stem == key[-1]), None)
    if maze is None:
        raise _NotThere(f"maze {key[-1]} is not in the folder")
    mdp = prepare_mdp(config, maze)
    return evaluate_policy(mdp, uniform_policy(mdp), config.gamma, config.max_steps, success=False).value


def _point(run: RunData, target: dict[str, Any]) -> int | None:
    """In a sweep, the point of the claim's method whose swept keys have the claim's values (`at`)."""
    at = target.get("at") or {}
    if "point" not in run.evals:
        return None
    from mwurl_cli.analysis.study import read_points

    method = target["method"]
    for p in read_points(run):
        if method in p.methods and p.phase == "tune" and all(_same(p.values, method, k, v) for k, v in at.items()):
            return p.id
    raise _NotThere(f"no point of {method} at {at}")


def _same(values: dict[str, Any], method: str, key: str, want: Any) -> bool:
    have = values.get(f"methods.{method}.{key}", values.get(key))
    if isinstance(have, (int, float)) and isinstance(want, (int, float)):
        return math.isclose(have, want, rel_tol=1e-12, abs_tol=1e-12)
    return have == want
