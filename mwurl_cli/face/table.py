"""The summary table of a comparison as the terminal shows it: the columns that fit its width, most important first
(the final return and its interval among the first, so an 80-column terminal shows them), never a cut number.

Each column of a maze is written to one precision, four significant digits of its largest magnitude, so its numbers
line up and compare at a glance; a star marks the best of a column, on the numbers as shown (so that values that
print alike are ties, and all of them are marked), and only where the column's own measure says "best": episodes to
5% only among the methods that end within 5% of the optimum in every seed.
"""

from __future__ import annotations

import math
import os
import sys
import textwrap
from dataclasses import dataclass
from typing import Any

import typer


@dataclass(frozen=True)
class Column:
    header: str
    key: str | None  # the summary row's value (None: made from several, see `_text`)
    best: str = ""  # "high" or "low" where a star marks the best, else ""
    kind: str = "number"  # number, text, count, percent, probability


#: The table's columns, most important first.
COLUMNS = (
    Column("maze", "maze", kind="text"),
    Column("method", "method", kind="text"),
    Column("deployed", "value", "high"),  # what chooses the best method (see analysis.comparable.best_labels)
    Column("gap", "gap", "low"),
    Column("p vs best", "p_vs_best", kind="probability"),
    Column("seeds", "seeds", kind="count"),
    Column("final return", "final_return", "high"),
    Column("95% CI", None, kind="text"),
    Column("optimal", "optimal"),
    Column("success", "success", "high", kind="probability"),
    Column("behaviour", "behaviour_value", "high"),
    Column("no goal", "no_goal", kind="percent"),
    Column("IQM", "final_return_iqm", "high"),
    Column("to 5%", "episodes_to_5pct", "low", kind="count"),
    Column("stationary", "stationary"),
    Column("gap/first", "gap_vs_first", kind="percent"),
    Column("steps/s", "steps_per_second", kind="rate"),
    Column("time s", "wall_seconds", kind="rate"),
)
LEGEND = (
    "final return: mean over seeds of the last 10% of episodes, its 95% bootstrap CI and IQM; deployed, gap, "
    "success: exact, of the policy the method deploys at the end; no goal: the share of seeds whose deployed policy "
    "never reaches a goal within max_steps (it loops); behaviour: of what it does while learning; "
    "best method: the highest mean deployed value (all within 1e-9 of it are best); p vs best: Mann-Whitney U of "
    "the seeds' deployed values against it; * best of its column (ties all marked); to 5%: median episodes until "
    "the gap is within 5% of |optimal|"
)


def fitted() -> bool:
    """Whether the table is fitted to a width: at a terminal, or where COLUMNS says a width (rich reads it too);
    else (a pipe, a log file) every column at its full width."""
    return sys.stdout.isatty() or os.environ.get("COLUMNS", "").strip().isdigit()


def print_summary(rows: list[dict[str, Any]], title: str, wide: bool = False, quiet: bool = False) -> None:
    """The table; on a terminal only the columns that fit its width, and a line naming the others; the legend once
    (not with `quiet`)."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    cells = summary_cells(rows)
    widths = [max([len(c.header), *(len(r[i][0]) for r in cells)]) for i, c in enumerate(COLUMNS)]
    tty = fitted()
    width = Console().width if tty else 10_000
    shown = len(COLUMNS) if wide or not tty else 2
    while shown < len(COLUMNS) and sum(w + 3 for w in widths[: shown + 1]) + 1 <= width:
        shown += 1
    table = Table(title=title, title_justify="left")
    for c in COLUMNS[:shown]:
        table.add_column(c.header, justify="left" if c.kind == "text" and c.key else "right", no_wrap=True)
    for row in cells:
        table.add_row(*(Text(text, style="bold" if best else "") for text, best in row[:shown]))
    console = Console(width=max(width, sum(w + 3 for w in widths[:shown]) + 1)) if tty else Console(width=10_000)
    console.print(table)
    wrap = (lambda t: textwrap.fill(t, width)) if tty else (lambda t: t)
    if shown < len(COLUMNS):
        rest = ", ".join(c.header for c in COLUMNS[shown:])
        typer.echo(wrap(f"not shown at this width: {rest} (all in summary.csv; --wide prints every column)"))
    if not quiet:
        typer.echo(wrap(LEGEND))


def summary_cells(rows: list[dict[str, Any]]) -> list[list[tuple[str, bool]]]:
    """Each row of the summary as (text, best of its maze) per column of COLUMNS."""
    out = []
    for maze in dict.fromkeys(r["maze"] for r in rows):
        group = [r for r in rows if r["maze"] == maze]
        digits = {c.key: _decimals([r[c.key] for r in group]) for c in COLUMNS if c.kind == "number"}
        digits["ci"] = _decimals([v for r in group for v in (r["final_return_lo"], r["final_return_hi"])])
        texts = [[_text(c, r, digits) for c in COLUMNS] for r in group]
        stars = [_stars(c, group, [t[i] for t in texts]) for i, c in enumerate(COLUMNS)]
        for j, _ in enumerate(group):
            out.append([(texts[j][i] + ("*" if stars[i][j] else ""), stars[i][j]) for i in range(len(COLUMNS))])
    return out


def _decimals(values: list[float]) -> int:
    """Decimals that give the largest magnitude four significant digits (at most 6, at least 0)."""
    finite = [abs(v) for v in values if isinstance(v, float | int) and math.isfinite(v)]
    top = max(finite, default=0.0)
    if top == 0:
        return 1
    return max(0, min(6, 3 - math.floor(math.log10(top))))


def _number(x: float, decimals: int) -> str:
    if math.isinf(x):
        return "never"
    if math.isnan(x):
        return "-"
    text = f"{x:.{decimals}f}"
    return "0" + text[2:] if text.startswith("-0") and float(text) == 0 else text  # -0.0 shows as 0.0


def _text(c: Column, r: dict[str, Any], digits: dict[str, int]) -> str:
    if c.key is None:  # the final return's interval
        if math.isnan(r["final_return_lo"]):
            return "(1 seed)"
        return f"[{_number(r['final_return_lo'], digits['ci'])}, {_number(r['final_return_hi'], digits['ci'])}]"
    value = r[c.key]
    if c.kind == "text":
        return str(value)
    if c.kind == "count":
        text = _number(float(value), 0)
        if c.key == "episodes_to_5pct" and r["reached_5pct"] != r["seeds"]:
            text += f" ({r['reached_5pct']}/{r['seeds']})"
        return text
    if c.kind == "probability":
        return "best" if c.key == "p_vs_best" and r["best"] else _number(value, 3)
    if c.kind == "percent":
        return f"{100 * value:.1f}%"
    if c.kind == "rate":
        return "-" if not math.isfinite(value) else f"{value:.3g}"
    text = _number(value, digits[c.key])
    if c.key == "behaviour_value" and math.isfinite(r["behaviour_se"]):
        text += f" ±{r['behaviour_se']:.2g}"
    return text


def _stars(c: Column, group: list[dict[str, Any]], texts: list[str]) -> list[bool]:
    """Which rows are the best of the column, judged on the numbers as shown (ties are ties)."""
    if not c.best or len(group) < 2:
        return [False] * len(group)
    eligible = [_eligible(c, r) for r in group]
    shown = [_parse(t) for t in texts]
    values = [v for v, ok in zip(shown, eligible, strict=True) if ok and v is not None]
    if not values:
        return [False] * len(group)
    target = max(values) if c.best == "high" else min(values)
    return [ok and v == target for v, ok in zip(shown, eligible, strict=True)]


def _eligible(c: Column, r: dict[str, Any]) -> bool:
    """A row a star can go to: for episodes to 5%, one that gets there in every seed and ends there."""
    if c.key != "episodes_to_5pct":
        return True
    return r["reached_5pct"] == r["seeds"] and r["gap"] <= 0.05 * abs(r["optimal"]) + 1e-12


def _parse(text: str) -> float | None:
    try:
        return float(text.split(" ")[0])
    except ValueError:
        return None


def print_tables(result: Any, title: str, wide: bool = False, quiet: bool = False, per_maze: bool = False) -> None:
    """A comparison's tables, as `run` and `compare` print them: a suite's aggregates across its mazes, and its
    per-maze table only with `per_maze` (a line counting its rows else); any other comparison's summary table."""
    if result.suite is not None:
        print_suite(result.suite, quiet)
    if result.suite is None or per_maze:
        print_summary(result.rows, title, wide, quiet)
    else:
        rows = len(result.rows)
        typer.echo(f"per maze: {rows} rows in summary.csv (mwurl compare --per-maze prints them and draws each maze)")


def print_suite(suite: Any, quiet: bool = False) -> None:
    """A suite's aggregates across its mazes, one row per method (see `suite_cells`), and what they mean."""
    from rich.console import Console
    from rich.table import Table

    headers, rows = suite_cells(suite)
    table = Table(title=f"across the suite: {suite.seeds}, final normalized score", title_justify="left")
    for header in headers:
        table.add_column(header, justify="left" if header == "method" else "right", no_wrap=True)
    for row in rows:
        table.add_row(*row)
    Console(width=max(Console().width, 100) if fitted() else 10_000).print(table)
    if not quiet:
        typer.echo(SUITE_LEGEND)


SUITE_LEGEND = (
    "normalized score: (V - V_uniform) / (V* - V_uniform) of the deployed policy, exact (the uniform random policy 0, "
    "the optimum 1); IQM over every run on every maze, median and mean of the per-maze means, optimality gap "
    "1 - mean(min(score, 1)); [95% stratified bootstrap interval: runs resampled within each maze]; * best: the "
    "highest mean score; P(best >): its run beats the method's on a maze, averaged over mazes"
)


def suite_cells(suite: Any) -> tuple[list[str], list[list[str]]]:
    """The headers and rows of a suite's table: rliable's estimates of the final normalized score, each with its
    stratified 95% interval, and the probability that a run of the best method beats the method's."""
    headers = ["method", "IQM", "median", "mean", "optimality gap", f"P({suite.best} >)"]
    rows = []
    for c in suite.curves:
        cells = [_interval(c.estimates[m]) for m in ("IQM", "Median", "Mean", "Optimality gap")]
        better = suite.improvement.get(c.label)
        label = c.label + ("*" if c.label == suite.best else "")
        rows.append([label, *cells, _interval(better) if better is not None else "-"])
    return headers, rows


def _interval(e: Any) -> str:
    """An estimate and its interval, three decimals (-0.000 written 0.000)."""

    def text(x: float) -> str:
        return f"{x:.3f}".replace("-0.000", "0.000")

    return text(e.point) if e.lo != e.lo else f"{text(e.point)} [{text(e.lo)}, {text(e.hi)}]"  # NaN: one run


def print_claims(claims: list[Any]) -> None:
    """A config's claims beside mwurl's numbers (`analysis.reproductions.Measured`): the claim and its source, the
    published number, mwurl's (the mean over seeds with its standard error, the exact number, or an ordering's
    difference), the rule and whether it holds; nothing where the config states none."""
    if not claims:
        return
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    table = Table(title="claims: published beside mwurl's (mean ± SE over seeds, or exact)", title_justify="left")
    for header in ("claim", "source", "published", "mwurl", "seeds", "rule", ""):
        table.add_column(header, justify="right" if header in ("published", "mwurl", "seeds") else "left")
    for m in claims:
        verdict = "holds" if m.holds else "-" if m.holds is None else "FAILS"
        table.add_row(
            *map(
                Text,
                (
                    m.claim["what"],
                    m.claim["source"],
                    m.published,
                    claimed_text(m),
                    str(m.seeds or "-"),
                    m.rule or m.note,
                    verdict,
                ),
            )
        )
    tty = sys.stdout.isatty()
    Console(width=None if tty else 10_000).print(table)
    held = sum(m.holds is True for m in claims)
    typer.echo(f"{held} of {len(claims)} claims hold by their rules" + ("" if held == len(claims) else "; see above"))


def claimed_text(m: Any) -> str:
    """mwurl's number of a claim as the table shows it: the mean with its spread, or an ordering's difference."""
    if math.isnan(m.value):
        return "-"
    sign = "+" if "than" in m.claim else ""
    text = f"{m.value:{sign}.4g}"
    return text + (f" ± {m.spread:.2g}" if m.spread and math.isfinite(m.spread) else "")
