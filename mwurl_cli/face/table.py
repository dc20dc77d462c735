"""The summary table of a comparison as the terminal shows it: the columns that fit, most important first."""

from __future__ import annotations

import sys
from typing import Any

import typer

#: The summary table's columns, most important first: (header, row key marked * where best, higher is better).
SUMMARY_COLUMNS = (
    ("maze", None, False),
    ("method", None, False),
    ("deployed", "value", True),
    ("optimal", None, False),
    ("gap", "gap", False),
    ("success", "success", True),
    ("behaviour", "behaviour_value", True),
    ("stationary", None, False),
    ("final return", "final_return", True),
    ("95% CI", None, False),
    ("seeds", None, False),
    ("gap/first", None, False),
    ("to 5%", "episodes_to_5pct", False),
    ("IQM", "final_return_iqm", True),
    ("p vs best", None, False),
    ("steps/s", "steps_per_second", True),
    ("time s", None, False),
)


def print_summary(rows: list[dict[str, Any]], title: str, wide: bool = False) -> None:
    """The summary table: per maze and method, the best of each column marked with *; on a terminal only the
    columns that fit its width, most important first (never a cut number), and a line naming the others."""
    import textwrap

    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    cells = summary_cells(rows)
    widths = [max([len(h), *(len(r[i][0]) for r in cells)]) for i, (h, _, _) in enumerate(SUMMARY_COLUMNS)]
    tty = sys.stdout.isatty()
    width = Console().width if tty else 10_000
    shown = len(SUMMARY_COLUMNS) if wide or not tty else 2
    while shown < len(SUMMARY_COLUMNS) and sum(w + 3 for w in widths[: shown + 1]) + 1 <= width:
        shown += 1
    table = Table(title=title, title_justify="left")
    for header, _, _ in SUMMARY_COLUMNS[:shown]:
        table.add_column(header, justify="left" if header in ("maze", "method") else "right", no_wrap=True)
    for row in cells:
        table.add_row(*(Text(text, style="bold" if best else "") for text, best in row[:shown]))
    console = Console(width=max(width, sum(w + 3 for w in widths[:shown]) + 1)) if tty else Console(width=10_000)
    console.print(table)
    wrap = (lambda t: textwrap.fill(t, width)) if tty else (lambda t: t)
    if shown < len(SUMMARY_COLUMNS):
        rest = ", ".join(h for h, _, _ in SUMMARY_COLUMNS[shown:])
        typer.echo(wrap(f"not shown at this width: {rest} (all of them in summary.csv; --wide prints every column)"))
    typer.echo(
        wrap(
            "deployed (value), gap, success: exact, of the policy the method deploys, at the last evaluation "
            "point; behaviour: the value of what it does while learning (exploration, sampling, rounds), exact, "
            "or estimated ± its standard error; optimal: the "
            "best over all policies, which may act differently as the end nears; stationary: the value of "
            "the greedy policy of Q*, what a stationary learner can reach; final return: "
            "mean over seeds of the last 10% of episodes, with its 95% bootstrap interval; to 5%: median "
            "episodes until the gap is within 5% of |optimal|; p vs best: two-sided Mann-Whitney U on the "
            "seeds' final returns; * marks the best of a column"
        )
    )


def summary_cells(rows: list[dict[str, Any]]) -> list[list[tuple[str, bool]]]:
    """Each row of the summary as (text, best of its maze) per column of SUMMARY_COLUMNS."""
    import math

    def fmt(x: float, digits: int = 4) -> str:
        return "never" if math.isinf(x) else "-" if math.isnan(x) else f"{x:.{digits}g}"

    out = []
    for maze in dict.fromkeys(r["maze"] for r in rows):
        group = [r for r in rows if r["maze"] == maze]
        winners = {}
        for _, key, high in SUMMARY_COLUMNS:
            vals = [r[key] for r in group if key and math.isfinite(r[key])]
            if key and len(group) > 1 and vals:
                target = max(vals) if high else min(vals)
                winners[key] = {r["method"] for r in group if r[key] == target}
        for r in group:
            reach = fmt(r["episodes_to_5pct"]) + (
                "" if r["reached_5pct"] == r["seeds"] else f" ({r['reached_5pct']}/{r['seeds']})"
            )
            ci = (
                "no interval (1 seed)"
                if math.isnan(r["final_return_lo"])
                else f"[{fmt(r['final_return_lo'])}, {fmt(r['final_return_hi'])}]"
            )
            texts = [
                maze,
                r["method"],
                fmt(r["value"]),
                fmt(r["optimal"]),
                fmt(r["gap"]),
                f"{r['success']:.3f}",
                fmt(r["behaviour_value"]) + (f" ±{r['behaviour_se']:.2g}" if math.isfinite(r["behaviour_se"]) else ""),
                fmt(r["stationary"]),
                fmt(r["final_return"]),
                ci,
                str(r["seeds"]),
                f"{100 * r['gap_vs_first']:.1f}%",
                reach,
                fmt(r["final_return_iqm"]),
                "best" if r["best"] else fmt(r["p_vs_best"], 2),
                fmt(r["steps_per_second"], 3),
                fmt(r["wall_seconds"], 3),
            ]
            best = [bool(key) and r["method"] in winners.get(key, ()) for _, key, _ in SUMMARY_COLUMNS]
            out.append([(t + ("*" if b else ""), b) for t, b in zip(texts, best, strict=True)])
    return out
