"""The numbers behind each figure, as the table written beside it (plots/NAME.csv for plots/NAME.png).

Aggregate figures (learning, aggregates, reliability, a sweep's sensitivity) are written long: one row per drawn
point, `panel, method, x, y, lo, hi` (lo and hi empty where there is no interval). Figures of rows (final policies,
a method's own figures, a heatmap) are written as the rows they draw, led by the method. Generic: every figure's data
comes from `analysis.figure_data` and `analysis.study` (passed in), whatever the method.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

import numpy as np

LONG = ("panel", "method", "x", "y", "lo", "hi")


def learning_table(m: Any) -> tuple[tuple[str, ...], list[tuple]]:
    """The learning figure: return, exact value, success and (where it differs) the behaviour's value per method."""
    rows: list[tuple] = []
    for c in m.curves:
        for panel, band in (("return", c.returns), ("exact value", c.value), ("success", c.success)):
            rows += _band(panel, c.label, band)
        if c.behaviour is not None:
            rows += [("behaviour value", c.label, x, y, "", "") for x, y in zip(c.value.x, c.behaviour, strict=True)]
    return LONG, rows


def aggregates_table(m: Any) -> tuple[tuple[str, ...], list[tuple]]:
    """The interval estimates: one row per method and metric (x empty)."""
    rows = [
        (metric, c.label, "", e.point, _or_empty(e.lo), _or_empty(e.hi))
        for c in m.curves
        for metric, e in c.estimates.items()
    ]
    return LONG, rows


def reliability_table(m: Any) -> tuple[tuple[str, ...], list[tuple]]:
    """The performance profile (x: tau), the probability of improvement of the best (x empty) and the sample
    efficiency (x: episode)."""
    tau, profile = m.profile
    rows: list[tuple] = []
    for label, band in profile.items():
        rows += _band("performance profile", label, band)
    rows += [
        (f"P({m.best} > method)", label, "", e.point, _or_empty(e.lo), _or_empty(e.hi))
        for label, e in m.improvement.items()
    ]
    for c in m.curves:
        rows += _band("sample efficiency (IQM)", c.label, c.efficiency)
    return LONG, rows


def sensitivity_table(panel: Any) -> tuple[tuple[str, ...], list[tuple]]:
    """A sweep's sensitivity figure: per method and measure, the mean and interval at each value of the key."""
    rows = [
        (measure, line.method, x, mean[i], _or_empty(lo[i]), _or_empty(hi[i]))
        for line in panel.lines
        for measure, (mean, lo, hi) in line.y.items()
        for i, x in enumerate(line.x)
    ]
    return LONG, rows


def heatmap_table(heat: Any) -> tuple[tuple[str, ...], list[tuple]]:
    """A sweep's heatmap: the value at each pair of the two keys (NaN where no point ran)."""
    rows = [(heat.method, y, x, heat.z[j, i]) for j, y in enumerate(heat.y) for i, x in enumerate(heat.x)]
    return ("method", heat.keys[1], heat.keys[0], "value"), rows


def rows_table(label: str, table: dict[str, np.ndarray]) -> tuple[tuple[str, ...], list[tuple]]:
    """Rows a figure draws as they are (a policy, a method's log), led by the method's label."""
    names = tuple(k for k in table if k != "method")
    return ("method", *names), [(label, *row) for row in zip(*(table[k].tolist() for k in names), strict=True)]


def csv_text(header: tuple[str, ...], rows: list[tuple]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)  # a NumPy scalar is written as str() writes it, which is how its .item() reads
    return buf.getvalue()


def _band(panel: str, label: str, band: Any) -> list[tuple]:
    lo = band.lo if band.lo is not None else [""] * len(band.x)
    hi = band.hi if band.hi is not None else [""] * len(band.x)
    return [
        (panel, label, x, y, _or_empty(a), _or_empty(b)) for x, y, a, b in zip(band.x, band.mean, lo, hi, strict=True)
    ]


def _or_empty(v: Any) -> Any:
    return "" if v == "" or (isinstance(v, float | np.floating) and math.isnan(v)) else v
