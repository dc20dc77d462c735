"""The figures of a comparison, as jobs of plain data (`figure_jobs`), each with its caption: what the figure shows
and how to read it, as a paper's caption says it. The figures carry no sentence of their own (a suptitle is what a
caption replaces): each caption is written beside them (plots/figures.json) and under its figure in the report.
This module imports no matplotlib, so jobs are made before the processes that draw them have loaded it."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

INTERVAL = "95% percentile-bootstrap interval over seeds"

#: A method's own lines, or a learning figure's exact panels, are drawn seed by seed up to this many seeds (and as
#: the mean with its band above it): a band over two or three seeds says less than the seeds themselves.
SEED_LINES = 3


@dataclass(frozen=True)
class Job:
    """One figure to draw, as plain data a worker process can be sent: its file's stem, its kind (a key of KINDS),
    what it draws, the maze it belongs to, its caption and, for a method's own figure, the method label."""

    stem: str
    kind: str
    data: Any
    maze: str
    caption: str
    method: str | None = None  # the method label whose own figure it is (none for a maze's or a sweep's)


def figure_jobs(mazes: list[Any], sweeps: list[tuple[list[Any], list[Any]]], suite: Any = None) -> list[Job]:
    """Every figure of a comparison (see the module): a suite's aggregates across its mazes first, then a sweep's,
    then one set per maze, each method's own last. A figure with nothing to draw is not a job (the reliability
    figure of one method alone)."""
    jobs: list[Job] = []
    if suite is not None:
        jobs.append(Job("suite-aggregates", "aggregates", suite, "suite", suite_aggregates(suite)))
        if len(suite.curves) > 1:
            jobs.append(Job("suite-reliability", "reliability", suite, "suite", suite_reliability(suite)))
    for panels, heats in sweeps:
        jobs += [Job(f"{p.maze}-sweep-{slug(p.name)}", "sensitivity", p, p.maze, sensitivity(p)) for p in panels]
        jobs += [Job(f"{h.maze}-{slug(h.method)}-heatmap", "heatmap", h, h.maze, heatmap(h)) for h in heats]
    for m in mazes:
        jobs += [Job(f"{m.maze}-learning", "learning", m, m.maze, learning(m))]
        jobs += [Job(f"{m.maze}-aggregates", "aggregates", m, m.maze, aggregates(m))]
        if len(m.curves) > 1:
            jobs.append(Job(f"{m.maze}-reliability", "reliability", m, m.maze, reliability(m)))
        if any(c.table is not None or (c.policy is not None and m.maze_text) for c in m.curves):
            jobs.append(Job(f"{m.maze}-policies", "policies", m, m.maze, policies(m)))
        for c in m.curves:
            for spec, rows, params in c.figures:
                data = (m.maze, c.label, c.seeds, spec, rows, params)
                caption = own(m.maze, c.label, c.seeds, spec)
                jobs.append(Job(f"{m.maze}-{slug(c.label)}-{spec.suffix}", "own", data, m.maze, caption, c.label))
    return jobs


#: What a drawing process loads before its first job (see run.pool.warm): the figures, matplotlib, and what the
#: jobs' data and the methods' own figures are made of.
DRAWING_MODULES = [
    "mwurl_cli.figures.worker",
    "mwurl_cli.figures.draw",
    "mwurl_cli.analysis.figure_data",
    "mwurl_cli.methods",
    "mwurl_cli.run.pool",
]


def slug(label: str) -> str:
    """A label as part of a file name."""
    return re.sub(r"-{2,}", "-", "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in label)).strip("-")


def suite_aggregates(s: Any) -> str:
    return (
        f"Across the suite, {s.seeds}: interval estimates of the final normalized score, (V - V_uniform) / "
        "(V* - V_uniform) of the deployed policy, exact (uniform random policy 0, optimum 1): the median and the mean "
        "of the per-maze means, the interquartile mean of every run on every maze, and the optimality gap "
        "1 - mean(min(score, 1)), as rliable defines them. Tick: the estimate; bar: the 95% stratified bootstrap "
        "interval (runs resampled within each maze)."
    )


def suite_reliability(s: Any) -> str:
    return (
        f"Across the suite, {s.seeds}, on the final normalized score. Left: the performance profile, the fraction "
        "of all runs on all mazes above each threshold. Middle: the probability of improvement of "
        f"{s.best} (the best method: the highest mean score) over each other method, P(X > Y) + P(X = Y) / 2 for a "
        "run of each on a maze, averaged over mazes. Right: sample efficiency, the interquartile mean over every "
        "run on every maze at each evaluation point. Bands and bars: 95% stratified bootstrap intervals."
    )


def learning(m: Any) -> str:
    few = all(c.seeds <= SEED_LINES for c in m.curves)
    exact = "thin lines: each seed" if few else f"bands: the {INTERVAL}"
    return (
        f"{m.maze}, {m.seeds}. Left: the return per episode, a trailing mean over {m.window} episode"
        f"{'s' if m.window > 1 else ''}, mean over seeds with the {INTERVAL}. Middle: the exact value of each "
        "method's deployed policy at each evaluation point (dotted: of the policy it behaves by while learning, "
        "where that differs); dashed black: the optimal value. Right: the exact probability that the deployed policy "
        f"reaches a goal within max_steps. Exact panels: the mean over seeds, {exact}. Markers tell apart lines that "
        "lie on each other; a method whose deployed policy swings between evaluations is drawn thin, under the "
        "others."
    )


def aggregates(m: Any) -> str:
    return (
        f"{m.maze}, {m.seeds}: interval estimates of the exact value of each method's deployed policy at the last "
        "evaluation point (median, interquartile mean and mean over seeds) and of its exact optimality gap (the "
        f"optimal value minus it). Tick: the estimate; bar: the {INTERVAL}."
    )


def reliability(m: Any) -> str:
    return (
        f"{m.maze}, {m.seeds}, on the exact value of the deployed policy. Left: the performance profile, the "
        "fraction of seeds whose final value is above each threshold. Middle: the probability of improvement of "
        f"{m.best} (the best method: the highest mean final value) over each other method, P(X > Y) + P(X = Y) / 2 "
        "for a seed of each. Right: sample efficiency, the interquartile mean over seeds at each evaluation point. "
        f"Bands and bars: the {INTERVAL}."
    )


def policies(m: Any) -> str:
    if any(c.policy is not None for c in m.curves) and m.maze_text:
        return (
            f"{m.maze}: each method's final policy (its first seed). An arrow is the most probable action in a cell, "
            "its length that action's probability; the colour is the exact state value, on one scale for every "
            "method."
        )
    return (
        f"{m.maze}: each method's final policy (its first seed) in the model's first states: the exact state value, "
        "the most probable action and its probability; every state is in policy-table.csv."
    )


def own(maze: str, label: str, seeds: int, spec: Any) -> str:
    return f"{maze}, {label}: {spec.title}, {seeds} seed{'s' if seeds != 1 else ''}."


def sensitivity(panel: Any) -> str:
    return (
        f"{panel.maze}: sensitivity to {panel.name}, {panel.seeds} tuning seeds a point; each measure's mean over "
        f"them with the {INTERVAL}."
    )


def heatmap(heat: Any) -> str:
    return (
        f"{heat.maze}, {heat.method}: the exact value of the deployed policy at the end over the grid of "
        f"{heat.keys[0]} and {heat.keys[1]}, mean over {heat.seeds} tuning seeds; blank: a point not run."
    )
