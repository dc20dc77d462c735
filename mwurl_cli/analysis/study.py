"""A sweep's results read back: each point as a run of its own (`views`), sweep.csv (per point, method and maze:
final return, exact deployed value, gap, success and interim performance, each with its interval) and the data of
the parameter-study figures (`sensitivity`, `heatmaps`)."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from mwurl_cli.analysis.stats import bootstrap_ci, final_window
from mwurl_cli.config.sweep import shown_value
from mwurl_cli.errors import MwurlError
from mwurl_cli.files import write_atomic
from mwurl_cli.folder.layout import POINTS_CSV
from mwurl_cli.folder.results import RunData
from mwurl_cli.params import load_plain

SWEEP_CSV = "sweep.csv"
#: Interim performance: the mean exact value over the evaluation points in the first INTERIM of the episodes (after
#: episode 0, which every point of a method shares), as Sutton & Barto's Figure 6.3 reports early performance.
INTERIM = 0.1
MEASURES = ("final_return", "value", "interim", "auc")


def is_sweep(run: RunData) -> bool:
    return "point" in run.evals


@dataclass(frozen=True)
class PointRow:
    """A line of points.csv."""

    id: int
    phase: str
    of: int | None
    methods: tuple[str, ...]
    values: dict[str, Any]


def read_points(run: RunData) -> list[PointRow]:
    path = run.path / POINTS_CSV
    if not path.is_file():
        raise MwurlError(f"{path}: missing; a sweep's folder keeps its points there")
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.DictReader(f)
        keys = [k for k in reader.fieldnames or [] if k not in ("point", "phase", "of", "methods", "seeds")]
        try:
            return [
                PointRow(
                    int(r["point"]),
                    r["phase"],
                    int(r["of"]) if r["of"] else None,
                    tuple(r["methods"].split()),
                    {k: load_plain(r[k]) for k in keys if r[k] != ""},
                )
                for r in reader
            ]
        except (KeyError, ValueError, yaml.YAMLError) as e:
            raise MwurlError(f"{path}: damaged ({e})") from None


def swept_keys(run: RunData) -> list[str]:
    return list(run.config["sweep"]["params"])


def model_keys(run: RunData) -> list[str]:
    return [k for k in swept_keys(run) if not k.startswith("methods.")]


class _PointCsvs(Mapping):
    """A method log of the folder, only the rows of one point, without the point column, mazes renamed."""

    def __init__(self, extras: Mapping, point: int, rename: dict[str, str]):
        self._extras, self._point, self._rename, self._data = extras, point, rename, {}

    def __getitem__(self, name: str) -> dict[str, np.ndarray]:
        if name not in self._data:
            self._data[name] = _only(self._extras[name], self._point, self._rename)
        return self._data[name]

    def __contains__(self, name: object) -> bool:
        return name in self._extras

    def __iter__(self) -> Iterator[str]:
        return iter(self._extras)

    def __len__(self) -> int:
        return len(self._extras)


def _only(table: dict[str, np.ndarray], point: int, rename: dict[str, str]) -> dict[str, np.ndarray]:
    points = table["point"]
    if len(points) and (points[1:] >= points[:-1]).all():  # rows in plan order (a finished sweep): one slice
        lo, hi = np.searchsorted(points, point, "left"), np.searchsorted(points, point, "right")
        out = {k: v[lo:hi] for k, v in table.items() if k != "point"}
    else:
        mask = points == point
        out = {k: v[mask] for k, v in table.items() if k != "point"}
    if rename and "maze" in out:
        maze, named = out["maze"], out["maze"].copy()
        for m, r in rename.items():  # a point has few mazes: one comparison over the column each
            named[maze == m] = r
        out["maze"] = named
    return out


@dataclass
class PointView(RunData):
    """One point of a sweep as a run of its own (for the comparison): its rows alone, its mazes under names that
    tell points apart where that is needed."""

    names: dict[str, str] | None = None  # shown maze name -> the maze's own
    tuning: bool = False  # a tuning point's (its figures are the sweep's, not a comparison's of its own)

    def maze_text(self, maze: str) -> str | None:
        return super().maze_text((self.names or {}).get(maze, maze))


def views(run: RunData) -> list[RunData]:
    """The runs a sweep's comparison compares: its test points where it selected (each method's best point rerun
    on the test seeds: the final comparison uses those alone), else every point, its mazes named `maze p<id>`.
    Test points on the same maze and model values compare with each other; the model values, where swept, join
    the maze's name."""
    points = read_points(run)
    tests = [p for p in points if p.phase == "test"]
    models = model_keys(run)
    out = []
    for p in tests or points:
        mazes = dict.fromkeys(run.evals["maze"][run.evals["point"] == p.id].tolist())
        if tests:
            tag = ", ".join(f"{k}={p.values[k]}" for k in models if k in p.values)
            rename = {m: f"{m} [{tag}]" for m in mazes} if tag else {}
        else:
            rename = {m: f"{m} p{p.id}" for m in mazes}
        tasks = {label.partition("/")[2]: t for label, t in run.tasks.items() if label.startswith(f"point {p.id}/")}
        config = {**run.config, **_model_of(run.config, p)}
        out.append(
            PointView(
                run.path,
                config,
                run.manifest,
                _only(run.episodes, p.id, rename),
                _only(run.evals, p.id, rename),
                _PointCsvs(run.extras, p.id, rename),
                {v: k for k, v in rename.items()},
                p.phase == "tune",
                tasks={_renamed(k, rename): v for k, v in tasks.items()},  # each finished task's journal record
            )
        )
    return out


def _renamed(label: str, rename: dict[str, str]) -> str:
    method, maze, seed = label.split("/")
    return f"{method}/{rename.get(maze, maze)}/{seed}"


def _model_of(config: dict[str, Any], p: PointRow) -> dict[str, Any]:
    """The point's values of the model keys (dynamics, rewards, gamma, max_steps) as the config dict has them, so
    that the comparison keeps apart runs whose models differ."""
    out: dict[str, Any] = {}
    for key, value in p.values.items():
        parts = key.split(".")
        if parts[0] in ("dynamics", "rewards"):
            out[parts[0]] = {**config.get(parts[0], {}), **out.get(parts[0], {}), parts[1]: value}
        elif parts[0] in ("gamma", "max_steps", "episodes"):
            out[parts[0]] = value
    return out


def sweep_rows(run: RunData, measures: dict[tuple, list[dict[str, float]]], seed: int = 0) -> list[dict[str, Any]]:
    """sweep.csv: one row per point, method and maze (tuning and test points), its swept values, the seeds, and the
    mean over seeds with its 95% bootstrap interval of the final return (last 10% of episodes), the exact value at
    the last point, its gap and success, the interim performance (see INTERIM) and the mean exact value over all
    evaluation points (auc, the selection's default metric; `final` is `value`)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    keys = swept_keys(run)
    rows = []
    for p in read_points(run):
        for method in p.methods:
            for maze in dict.fromkeys(run.evals["maze"][run.evals["point"] == p.id].tolist()):
                seeds = measures.get((p.id, method, maze), [])
                if not seeds:
                    continue
                row: dict[str, Any] = {"point": p.id, "phase": p.phase, "of": "" if p.of is None else p.of}
                row |= {"method": method, "maze": maze}
                row |= {k: _cell(p.values.get(k, "")) for k in keys}
                row["seeds"] = len(seeds)
                for measure in (*MEASURES, "gap", "success"):
                    x = np.array([s[measure] for s in seeds])
                    row[measure] = float(x.mean())
                    if measure in MEASURES:
                        row[f"{measure}_lo"], row[f"{measure}_hi"] = bootstrap_ci(x, rng=rng)
                row["optimal"] = seeds[0]["optimal"]
                rows.append(row)
    return rows


def _cell(value: Any) -> Any:
    """A swept value in sweep.csv: a number or text as it is, a list or mapping as one line of YAML."""
    return shown_value(value) if isinstance(value, list | dict) else value


def seed_measures(run: RunData) -> dict[tuple[int, str, str], list[dict[str, float]]]:
    """(point, method, maze) -> each finished seed's measures, in seed order: computed once per run, from the rows
    grouped by one sort (a sweep of a thousand tasks is read in one pass, not one per task)."""
    ev, ep = run.evals, run.episodes
    returns = {key: ep["return"][rows] for key, rows in _groups(ep)}
    out: dict[tuple, list[dict[str, float]]] = {}
    for key, rows in _series(ev):
        episodes, values, r = ev["episode"][rows], ev["value"][rows], returns.get(key, np.zeros(0))
        if len(r) == 0 or len(r) < episodes[-1]:
            continue  # an unfinished seed
        early = (episodes > 0) & (episodes <= max(INTERIM * episodes[-1], episodes[min(1, len(episodes) - 1)]))
        out.setdefault(key[:3], []).append(
            {
                "final_return": float(r[-final_window(len(r)) :].mean()),
                "value": float(values[-1]),
                "interim": float(values[early].mean()) if early.any() else float(values[-1]),
                "auc": float(values.mean()),
                "gap": float(ev["gap"][rows][-1]),
                "success": float(ev["success"][rows][-1]),
                "optimal": float(ev["optimal"][rows][-1]),
            }
        )
    return out


def _series(evals: dict[str, np.ndarray]) -> Iterator[tuple[tuple, np.ndarray]]:
    """Each (point, method, maze, seed) of evals.csv with its rows in the order of their evaluation points."""
    for key, rows in _groups(evals):
        yield key, rows[np.argsort(evals["episode"][rows], kind="stable")]


def point_scores(evals: dict[str, np.ndarray], metric: str) -> dict[tuple[int, str, str], float]:
    """(point, method, maze) -> the mean over its seeds of `metric`: auc, the mean exact value over the evaluation
    points, or final, the last one's (sweep.csv's auc and value)."""
    out: dict[tuple[int, str, str], list[float]] = {}
    for key, rows in _series(evals):
        values = evals["value"][rows]
        out.setdefault(key[:3], []).append(float(values.mean()) if metric == "auc" else float(values[-1]))
    return {k: float(np.mean(v)) for k, v in out.items()}


def _groups(table: dict[str, np.ndarray]) -> list[tuple[tuple, np.ndarray]]:
    """The row indices of each (point, method, maze, seed) of a table (keys in order, rows in file order within a
    group): the runs of equal keys (a finished sweep's rows come task after task), merged where a task's rows come
    in several runs."""
    point, method, maze, seed = (table[k] for k in ("point", "method", "maze", "seed"))
    n = len(point)
    if n == 0:
        return []
    change = (point[1:] != point[:-1]) | (seed[1:] != seed[:-1]) | (method[1:] != method[:-1]) | (maze[1:] != maze[:-1])
    starts = np.concatenate([[0], np.flatnonzero(change) + 1])
    ends = np.concatenate([starts[1:], [n]])
    runs: dict[tuple, list[np.ndarray]] = {}
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        key = (int(point[a]), str(method[a]), str(maze[a]), int(seed[a]))
        runs.setdefault(key, []).append(np.arange(a, b))
    return [(key, parts[0] if len(parts) == 1 else np.concatenate(parts)) for key, parts in sorted(runs.items())]


def write_sweep(out_dir: Any, rows: list[dict[str, Any]], name: str = "") -> Any:
    """sweep.csv (sweep-<name>.csv for one of several folders compared together)."""
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    path = out_dir / (f"sweep-{name}.csv" if name else SWEEP_CSV)
    write_atomic(path, buf.getvalue())
    return path


@dataclass
class Line:
    """One method's sensitivity to one parameter: x values, and per measure the mean and interval at each x."""

    method: str
    key: str
    x: list[Any]
    y: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]  # measure -> (mean, lo, hi)
    marginal: list[str]  # the other swept keys averaged over


@dataclass
class Panel:
    """A sensitivity figure: one parameter name (alpha, eta, slip, ...) on one maze, a line per method."""

    maze: str
    name: str
    log: bool
    numeric: bool
    lines: list[Line]
    seeds: int
    random: bool


def sensitivity(
    run: RunData, rows: list[dict[str, Any]], measures: dict[tuple, list[dict[str, float]]], seed: int = 0
) -> list[Panel]:
    """The parameter-study figures' data, from the tuning points: per maze and parameter name (the last part of a
    swept key, so Q-learning's and Sarsa's alpha share a figure), a line per method over that key's values, each
    x the mean over the points with that value (a marginal over the method's other swept keys), with a bootstrap
    interval over the seeds of those points."""
    rng = np.random.Generator(np.random.PCG64(seed))
    params = run.config["sweep"]["params"]
    tune = [r for r in rows if r["phase"] == "tune"]
    panels: dict[tuple[str, str], Panel] = {}
    for key in swept_keys(run):
        if key == "mazes":
            continue
        name = key.split(".")[-1]
        spec = params[key]
        for maze in dict.fromkeys(r["maze"] for r in tune):
            methods = dict.fromkeys(r["method"] for r in tune if r["maze"] == maze)
            for method in methods:
                if key.startswith("methods.") and key.split(".")[1] != method:
                    continue
                mine = [r for r in tune if r["maze"] == maze and r["method"] == method and r[key] != ""]
                if not mine:
                    continue
                xs = sorted(dict.fromkeys(r[key] for r in mine), key=_order)
                y = {}
                for measure in MEASURES:
                    stats = [_pooled(measures, [r for r in mine if r[key] == x], measure, rng) for x in xs]
                    y[measure] = tuple(np.array(v) for v in zip(*stats, strict=True))
                others = [
                    k
                    for k in swept_keys(run)
                    if k != key and any(r[k] != "" for r in mine) and len({r[k] for r in mine}) > 1
                ]
                numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in xs)
                log = bool(spec.get("log")) if isinstance(spec, dict) else numeric and _spread(xs)
                panel = panels.setdefault(
                    (maze, name),
                    Panel(
                        maze,
                        name,
                        log,
                        numeric,
                        [],
                        min(r["seeds"] for r in mine),
                        run.config["sweep"].get("method") == "random",
                    ),
                )
                panel.lines.append(Line(method, key, xs, y, others))
    return list(panels.values())


def _order(x: Any) -> Any:
    return (0, x, "") if isinstance(x, int | float) and not isinstance(x, bool) else (1, 0, str(x))


def _spread(xs: list[Any]) -> bool:
    """A numeric list is drawn on a log axis when it is positive and spans at least a factor of 20."""
    return min(xs) > 0 and max(xs) / min(xs) >= 20


def _pooled(measures: dict, rows: list[dict[str, Any]], measure: str, rng: np.random.Generator) -> tuple:
    seeds = [s[measure] for r in rows for s in measures.get((r["point"], r["method"], r["maze"]), [])]
    lo, hi = bootstrap_ci(np.array(seeds), rng=rng)
    return float(np.mean(seeds)), lo, hi


@dataclass
class Heat:
    """A method with exactly two swept keys: the asymptotic value over the grid of their values."""

    maze: str
    method: str
    keys: tuple[str, str]
    x: list[Any]
    y: list[Any]
    z: np.ndarray  # (len(y), len(x)), NaN where no point
    seeds: int = 0  # the fewest seeds of a point


def heatmaps(run: RunData, rows: list[dict[str, Any]]) -> list[Heat]:
    """A heatmap for every method and maze whose tuning points vary exactly two keys (a grid sweep)."""
    if run.config["sweep"].get("method") == "random":
        return []
    out = []
    tune = [r for r in rows if r["phase"] == "tune"]
    for maze, method in dict.fromkeys((r["maze"], r["method"]) for r in tune):
        mine = [r for r in tune if r["maze"] == maze and r["method"] == method]
        varied = [k for k in swept_keys(run) if k != "mazes" and len({r[k] for r in mine}) > 1]
        if len(varied) != 2:
            continue
        kx, ky = varied
        xs = sorted({r[kx] for r in mine}, key=_order)
        ys = sorted({r[ky] for r in mine}, key=_order)
        z = np.full((len(ys), len(xs)), np.nan)
        for r in mine:
            z[ys.index(r[ky]), xs.index(r[kx])] = r["value"]
        out.append(Heat(maze, method, (kx, ky), xs, ys, z, min(r["seeds"] for r in mine)))
    return out
