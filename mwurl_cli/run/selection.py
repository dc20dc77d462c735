"""After a sweep's tuning points: each method's best point by the sweep's metric on the tuning seeds, recorded in the
manifest with a line per selection, and points.csv (every point's phase, methods, seeds and swept values)."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli.analysis.study import point_scores
from mwurl_cli.config.load import Config, Where
from mwurl_cli.config.sweep import check_spec, select_of, shown_value
from mwurl_cli.files import write_atomic
from mwurl_cli.folder.layout import POINTS_CSV


def selection(config: Config, evals: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """Each method's best tuning point per maze and combination of model values, by the sweep's metric over the
    tuning seeds (mean over seeds; ties go to the lower point id), with the runner-up: what the manifest keeps and
    `with_tests` reruns. `evals`: evals.csv as columns."""
    spec_metric, test_seeds = select_of(config.sweep.get("select"), Where(config.source, None), config)
    scores = point_scores(evals, spec_metric)
    groups: dict[tuple, list[tuple[float, int]]] = {}
    for p in config.points:
        if p.phase != "tune":
            continue
        model = tuple((k, shown_value(v)) for k, v in p.values if not k.startswith("methods."))
        for method in p.methods:
            for maze in p.config.mazes:
                if (p.id, method, maze.stem) in scores:
                    groups.setdefault((model, method, maze.stem), []).append((scores[p.id, method, maze.stem], p.id))
    chosen = []
    for (_, method, maze), ranked in groups.items():
        ranked.sort(key=lambda x: (-x[0], x[1]))
        (best, winner), runner = ranked[0], (ranked[1] if len(ranked) > 1 else None)
        chosen.append(
            {
                "method": method,
                "maze": maze,
                "point": winner,
                "metric": spec_metric,
                "score": best,
                "runner_up": None if runner is None else {"point": runner[1], "score": runner[0]},
                "test_seeds": list(test_seeds),
            }
        )
    return chosen


def report(config: Config, chosen: list[dict[str, Any]]) -> list[str]:
    """One line per selection: which point won, its score on the tuning seeds, and by how much."""
    lines = []
    for c in chosen:
        won = config.points[c["point"]]
        what = ", ".join(f"{k}={shown_value(v)}" for k, v in won.values) or "its only point"
        line = f"{c['maze']}, {c['method']}: point {c['point']} ({what}) won on the tuning seeds, {c['metric']} "
        line += f"{c['score']:.6g}"
        if c["runner_up"] is not None:
            r = config.points[c["runner_up"]["point"]]
            rv = ", ".join(f"{k}={shown_value(v)}" for k, v in r.values)
            line += f", {c['score'] - c['runner_up']['score']:.4g} ahead of point {r.id} ({rv})"
        lines.append(line + f"; rerun on test seeds {_seed_range(c['test_seeds'])}")
    return lines


def _seed_range(seeds: list[int]) -> str:
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    return ", ".join(map(str, seeds))


def write_points(run_dir: Path, config: Config) -> None:
    """points.csv: point, phase, the tuning point a test point reruns, its methods, its seeds, each swept key."""
    keys = [k for k, _ in check_spec(config.sweep, Where(config.source, None), config).params]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["point", "phase", "of", "methods", "seeds", *keys])
    for p in config.points:
        values = dict(p.values)
        w.writerow(
            [
                p.id,
                p.phase,
                "" if p.of is None else p.of,
                " ".join(p.methods),
                _seed_range(list(p.config.seeds)),
                *(shown_value(values[k]) if k in values else "" for k in keys),
            ]
        )
    write_atomic(run_dir / POINTS_CSV, buf.getvalue())
