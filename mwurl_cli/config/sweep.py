"""Studies: a config's `sweep:` block (or `--sweep`) -> points, each a resolved config of its own; after the tuning
points, each method's best point rerun on test seeds that never overlap the tuning seeds.

    sweep:
      method: grid                  # or random (with samples and seed)
      params:                       # the dotted keys of --set
        methods.q-learning.alpha: [0.1, 0.3, 0.5]           # a list: grid values (random: drawn from it)
        methods.policy-experts.eta: {min: 0.01, max: 1, log: true}   # a range: random search only
        dynamics.slip: [0.0, 0.1]
      select: {metric: auc, test_seeds: 10}                  # optional

Keys under ``methods.NAME.`` sweep that method alone: a method's keys are crossed with each other and with the keys
outside ``methods`` (the *model* keys: mazes, dynamics, rewards, gamma, max_steps, ...), never with another
method's, so that sweeping Q-learning's alpha does not rerun policy-experts once per alpha. A point therefore runs
one swept method (or, together, the methods none of whose keys is swept) under one combination of model values.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mwurl_cli.config.load import TASKS_MAX, Config, Where, parse_override, parse_raw, read_config_text, validate_raw
from mwurl_cli.errors import MwurlError
from mwurl_cli.signals import check as check_signals

SWEEP_KEYS = ("method", "samples", "seed", "params", "select")
RANGE_KEYS = ("min", "max", "log", "int")
METRICS = {
    "auc": "the plain mean of the exact values at the evaluation points (each point counts the same: not an area)",
    "final": "the exact value at the last evaluation point",
}
POINTS_MAX = 100_000


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its id (its value in the `point` column), phase (tune, or test: a rerun of tuning
    point `of` on the test seeds), the swept keys' values, and its config (the methods it runs, its seeds)."""

    id: int
    phase: str
    values: tuple[tuple[str, Any], ...]
    config: Config
    of: int | None = None

    @property
    def methods(self) -> tuple[str, ...]:
        return self.config.method_names


@dataclass(frozen=True)
class Spec:
    """A sweep block, checked."""

    method: str
    samples: int
    seed: int
    params: tuple[tuple[str, Any], ...]  # key -> list of values, or a range mapping
    metric: str | None
    test_seeds: tuple[int, ...]


def load_study(
    path: str | Path,
    overrides: list[str] = (),
    options: dict[str, Any] | None = None,
    sweeps: list[str] = (),
    strict_claims: bool = True,
) -> Config:
    """A config with its sweep's tuning points (`Config.points`); a config without one is returned as it is.
    `sweeps`: `--sweep KEY=V1,V2,...` (grid values, crossed with the block's params; a key given both ways takes
    the command line's)."""
    text, base_dir = read_config_text(path)
    raw, where = parse_raw(text, str(path), overrides, options)
    if sweeps:
        block = raw.get("sweep") or {}
        params = block.get("params") or {} if isinstance(block, dict) else None
        if not isinstance(params, dict):
            raise MwurlError(f"{where.value(('sweep',))}: sweep must be a mapping with params (sweep: {{params: ...}})")
        raw["sweep"], block["params"] = block, params
        for expr in sweeps:
            key, values = _cli_sweep(expr)
            params[key] = values
            where.set_origin(("sweep", "params", key), f"--sweep {expr}")
    base = validate_raw(raw, where, base_dir, strict_claims)
    if base.sweep is None:
        return base
    spec = check_spec(base.sweep, where, base)
    raw = {k: v for k, v in raw.items() if k not in ("sweep", "claims")}  # a point runs, the study claims
    study = dataclasses.replace(base, points=tuple(tuning_points(spec, raw, where, base_dir, base)))
    tuning = sum(len(p.config.mazes) * len(p.methods) * len(p.config.seeds) for p in study.points)
    testing = test_stage(study)[0] if spec.metric else 0
    if tuning + testing > TASKS_MAX:
        raise MwurlError(
            f"{where.value(('sweep',))}: {len(study.points)} points, {tuning} tuning tasks and {testing} test tasks; "
            f"a run holds at most {TASKS_MAX} tasks (sweep fewer values, or use fewer seeds)"
        )
    return study


def test_stage(config: Config) -> tuple[int, int]:
    """(tasks, episodes) of a sweep's test stage: one run per selected (model values, method, maze) per test seed."""
    _, seeds = select_of(config.sweep.get("select"), Where(config.source, None), config)
    groups = {}
    for p in config.points:
        model = frozen(tuple((k, v) for k, v in p.values if not k.startswith("methods.")))
        for m in p.methods:
            for maze in p.config.mazes:
                groups[model, m, maze.stem] = p.config.episodes
    return len(groups) * len(seeds), sum(groups.values()) * len(seeds)


def _cli_sweep(expr: str) -> tuple[str, list[Any]]:
    key, sep, text = expr.partition("=")
    if not sep or not key.strip() or not text.strip():
        raise MwurlError(f"--sweep {expr}: expected KEY=V1,V2,... such as --sweep methods.q-learning.alpha=0.1,0.3")
    values = [parse_override(f"{key}={part}")[1] for part in text.split(",")]
    return key.strip(), values


def check_spec(block: Any, where: Where, base: Config) -> Spec:
    """The sweep block's own keys and values, checked before any point is made."""

    def at(*path: str) -> str:
        return where.value(("sweep", *path))

    if not isinstance(block, dict):
        raise MwurlError(f"{at()}: sweep must be a mapping of {', '.join(SWEEP_KEYS)}")
    for key in block:
        if key not in SWEEP_KEYS:
            raise MwurlError(
                f"{where.key(('sweep', str(key)))}: unknown key sweep.{key} (valid: {', '.join(SWEEP_KEYS)})"
            )
    method = block.get("method", "grid")
    if method not in ("grid", "random"):
        raise MwurlError(f"{at('method')}: sweep.method must be grid or random, not {method!r}")
    samples, seed = block.get("samples"), block.get("seed", 0)
    if method == "random" and not (isinstance(samples, int) and not isinstance(samples, bool) and samples >= 1):
        raise MwurlError(f"{at('samples')}: a random sweep needs samples, a count of points >= 1")
    if method == "grid" and samples is not None:
        raise MwurlError(f"{at('samples')}: sweep.samples is for method: random; a grid takes every combination")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63):
        raise MwurlError(f"{at('seed')}: sweep.seed must be an integer >= 0")
    params = block.get("params")
    if not isinstance(params, dict) or not params:
        raise MwurlError(f"{at('params')}: sweep.params must map dotted keys (as --set takes them) to values")
    checked = tuple((str(k), _values(str(k), v, method, where, base)) for k, v in params.items())
    metric, test_seeds = select_of(block.get("select"), where, base)
    return Spec(method, samples or 0, seed, checked, metric, test_seeds)


def _values(key: str, value: Any, method: str, where: Where, base: Config) -> Any:
    at = where.value(("sweep", "params", key))
    parts = key.split(".")
    if parts[0] == "methods" and (len(parts) < 3 or parts[1] not in base.method_names):
        raise MwurlError(
            f"{at}: sweep key {key}: {parts[1] if len(parts) > 1 else '?'} is not a method of this config "
            f"({', '.join(base.method_names)}); a method's key is methods.NAME.PARAMETER"
        )
    if parts[0] == "sweep":
        raise MwurlError(f"{at}: a sweep cannot sweep its own keys ({key})")
    if isinstance(value, list):
        if not value:
            raise MwurlError(f"{at}: sweep key {key} lists no values")
        return tuple(value)
    if isinstance(value, dict):
        if method == "grid":
            raise MwurlError(f"{at}: {key}: a range {{min, max}} needs method: random; a grid takes a list of values")
        unknown = set(value) - set(RANGE_KEYS)
        lo, hi = value.get("min"), value.get("max")
        if unknown or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in (lo, hi)) or lo > hi:
            raise MwurlError(
                f"{at}: {key}: a range is {{min: a, max: b, log: true|false, int: true|false}} with a <= b"
            )
        if value.get("log") and lo <= 0:
            raise MwurlError(f"{at}: {key}: a log range needs min > 0")
        return {"min": lo, "max": hi, "log": bool(value.get("log", False)), "int": bool(value.get("int", False))}
    raise MwurlError(f"{at}: sweep key {key} must be a list of values (or, for random, a range {{min, max}})")


def select_of(block: Any, where: Where, base: Config) -> tuple[str | None, tuple[int, ...]]:
    if block is None:
        return None, ()
    at = where.value(("sweep", "select"))
    if not isinstance(block, dict) or set(block) - {"metric", "test_seeds"}:
        raise MwurlError(f"{at}: sweep.select is {{metric: {' | '.join(METRICS)}, test_seeds: a count or a list}}")
    metric = block.get("metric", "auc")
    if metric not in METRICS:
        raise MwurlError(f"{at}: sweep.select.metric must be one of {', '.join(METRICS)}, not {metric!r}")
    seeds = block.get("test_seeds")
    start = max(base.seeds) + 1
    if isinstance(seeds, int) and not isinstance(seeds, bool) and 1 <= seeds <= 100_000:
        return metric, tuple(range(start, start + seeds))
    if isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
        if len(set(seeds)) != len(seeds) or min(seeds) < 0:
            raise MwurlError(f"{at}: sweep.select.test_seeds lists a seed twice, or one below 0")
        if overlap := sorted(set(seeds) & set(base.seeds)):
            raise MwurlError(f"{at}: test seeds {overlap} are also tuning seeds; test seeds must be others")
        return metric, tuple(seeds)
    raise MwurlError(f"{at}: sweep.select.test_seeds must be a count (10) or a list of seed indices")


def combinations(spec: Spec, keys: list[str]) -> list[dict[str, Any]]:
    """Every combination of the values of `keys` (grid: in the order the keys are listed, the last fastest)."""
    values = [dict(spec.params)[k] for k in keys]
    if math.prod(len(v) for v in values) > POINTS_MAX:
        raise MwurlError(f"sweep: {' x '.join(str(len(v)) for v in values)} combinations; at most {POINTS_MAX}")
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values)]


def _draw(value: Any, rng: np.random.Generator) -> Any:
    if isinstance(value, tuple):
        return value[int(rng.integers(len(value)))]
    lo, hi = value["min"], value["max"]
    x = math.exp(rng.uniform(math.log(lo), math.log(hi))) if value["log"] else float(rng.uniform(lo, hi))
    return int(round(x)) if value["int"] else float(x)


def tuning_points(spec: Spec, raw: dict, where: Where, base_dir: Path, base: Config) -> list[Point]:
    """The points, each validated as the config it is: per combination of the model keys' values, one point per
    swept method and combination of its own keys' values (in the config's order of methods), and one for the
    methods with no swept key. A random sweep draws `samples` values of every key (numpy's PCG64 seeded with the
    sweep's seed: the same seed, the same points) and splits each draw the same way."""
    own = {m: [k for k, _ in spec.params if k.startswith(f"methods.{m}.")] for m in base.method_names}
    model = [k for k, _ in spec.params if not k.startswith("methods.")]
    plain = [m for m in base.method_names if not own[m]]
    if spec.method == "random":
        rng = np.random.default_rng(spec.seed)
        draws = [{k: _draw(v, rng) for k, v in spec.params} for _ in range(spec.samples)]
        plan = [({k: d[k] for k in model}, [{k: d[k] for k in own[m]} if own[m] else None for m in own]) for d in draws]
    else:
        plan = [
            (combo, [combinations(spec, own[m]) if own[m] else None for m in own])
            for combo in combinations(spec, model)
        ]
    seen: set[tuple] = set()
    points: list[Point] = []
    tasks = 0
    for values, per_method in plan:
        check_signals()  # a sweep of many points: a Ctrl-C stops here
        groups = [([m], mine) for m, mine in zip(own, per_method, strict=True) if mine is not None]
        groups += [(plain, [{}])] if plain else []
        for methods, choices in sorted(groups, key=lambda g: base.method_names.index(g[0][0])):
            for choice in choices if isinstance(choices, list) else [choices]:
                point_values = (*values.items(), *choice.items())
                ident = (tuple(methods), frozen(point_values))
                if ident in seen:  # a random draw that repeats a point, or the plain group of a repeated draw
                    continue
                seen.add(ident)
                config = _point_config(raw, where, base_dir, len(points), point_values, methods)
                points.append(Point(len(points), "tune", point_values, config))
                tasks += len(config.mazes) * len(config.methods) * len(config.seeds)
                if tasks > TASKS_MAX:
                    raise MwurlError(
                        f"{where.value(('sweep',))}: more than {TASKS_MAX} tasks in its first {len(points)} points; "
                        "a run holds at most that: sweep fewer values, or use fewer seeds"
                    )
                if len(points) > POINTS_MAX:
                    raise MwurlError(f"{where.value(('sweep',))}: more than {POINTS_MAX} points; sweep fewer values")
    return points


def shown_value(value: Any) -> str:
    """A swept value as points.csv, the report and the messages write it: one line of YAML."""
    return yaml.safe_dump(value, default_flow_style=True, width=10**6).strip().removesuffix("...").strip()


def frozen(values: tuple) -> tuple:
    return tuple((k, yaml.safe_dump(v, default_flow_style=True)) for k, v in values)


def _point_config(raw: dict, where: Where, base_dir: Path, pid: int, values: tuple, methods: list[str]) -> Config:
    """The resolved config of one point: the base with its values set (errors name the point and key) and only
    its methods."""
    from mwurl_cli.config.load import assign_key

    mine = copy.deepcopy(raw)
    here = copy.copy(where)
    here.keys, here.values = dict(where.keys), dict(where.values)
    shown = ", ".join(f"{k}={shown_value(v)}" for k, v in values) or "the methods with no swept key"
    for key, value in values:
        assign_key(mine, tuple(key.split(".")), value, here, f"{where.source}: sweep point {pid} ({shown})")
    mine["methods"] = {m: mine["methods"][m] for m in methods}
    return validate_raw(mine, here, base_dir)


def with_tests(config: Config, chosen: list[dict[str, Any]]) -> Config:
    """The config with a test point per selected (method, maze): the winning point's config for that method and
    maze alone, on the test seeds."""
    tune = [p for p in config.points if p.phase == "tune"]
    tests = []
    for j, c in enumerate(chosen):
        winner = tune[c["point"]]
        mazes = tuple(m for m in winner.config.mazes if m.stem == c["maze"])
        methods = tuple((m, p) for m, p in winner.config.methods if m == c["method"])
        test_config = dataclasses.replace(
            winner.config, mazes=mazes, maze_entries=(), methods=methods, seeds=tuple(c["test_seeds"])
        )
        tests.append(Point(len(tune) + j, "test", winner.values, test_config, of=winner.id))
    return dataclasses.replace(config, points=(*tune, *tests))


def map_points(config: Config, change: Any, keep: Any = None) -> Config:
    """A sweep config with `change` (Config -> Config) applied to its base and every point, and only the methods
    `keep` names (a set; None keeps all): points left with none are dropped, and so are the sweep keys of the
    methods left out, so that the folder's config.yaml makes the same points again."""
    if keep is not None:
        block = dict(config.sweep)
        block["params"] = {
            k: v for k, v in block["params"].items() if not k.startswith("methods.") or k.split(".")[1] in keep
        }
        config = dataclasses.replace(config, sweep=block)
    points = []
    for p in config.points:
        methods = tuple((m, q) for m, q in p.config.methods if keep is None or m in keep)
        if methods:
            c = change(dataclasses.replace(p.config, methods=methods))
            points.append(dataclasses.replace(p, id=len(points), config=c))
    if not points:
        raise MwurlError(f"{config.source}: no point of the sweep runs the methods chosen")
    return dataclasses.replace(change(config), points=tuple(points))
