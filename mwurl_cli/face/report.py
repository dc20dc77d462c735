"""`mwurl report`: results folders as one self-contained HTML page, to hand on: the comparison's table and figures,
a section per method (its parameters, its own figures), a sweep's sensitivity figures and selection, and the
provenance a reviewer asks for. Figures are embedded (PNG as data), so the page needs no network and no server; it
reads on a phone and prints. No folder changes: the comparison is made in a temporary folder."""

from __future__ import annotations

import base64
import html
import importlib.metadata
import os
import platform
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from mwurl_cli import __version__, signals
from mwurl_cli.analysis.compare import CompareResult, compare_runs
from mwurl_cli.errors import printable
from mwurl_cli.face.table import LEGEND
from mwurl_cli.files import check_target, write_output
from mwurl_cli.folder.manifest import read_manifest
from mwurl_cli.folder.outputs import refuse_checked
from mwurl_cli.params import load_plain

STYLE = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;max-width:72rem;padding:1rem;
line-height:1.45;color:#1b1b1b}
h1{font-size:1.5rem;margin:.2rem 0}h2{font-size:1.2rem;margin-top:2rem;border-bottom:1px solid #ddd}
h3{font-size:1rem}figure{margin:1rem 0;break-inside:avoid}img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:.85rem;color:#555}.scroll{overflow-x:auto}table{border-collapse:collapse;font-size:.85rem}
td,th{border:1px solid #ddd;padding:.2rem .45rem;text-align:right;white-space:nowrap}
td:nth-child(-n+2),th:nth-child(-n+2){text-align:left}pre{background:#f6f6f6;padding:.6rem;overflow-x:auto;
font-size:.8rem}.meta{color:#555;font-size:.9rem}@media print{body{max-width:none}h2{break-before:auto}
.scroll{overflow:visible}}
"""
#: Sets data-images="loaded of all" on the body once the page has loaded (a check that every figure shows).
SCRIPT = (
    "window.addEventListener('load',function(){var i=document.images,n=0;for(var k=0;k<i.length;k++)"
    "{if(i[k].complete&&i[k].naturalWidth>0)n++}document.body.dataset.images=n+' of '+i.length})"
)


def write_report(run_dirs: list[Path], out: Path) -> Path:
    """The report of `run_dirs` into the HTML file `out`, whole or not at all; returns it. A target that is a file a
    results folder checks, a folder, a FIFO or a device is refused before any work. The figures one folder's
    `mwurl compare` or `mwurl plot` drew are used as they are where they were drawn from the folder as it is
    (plots/figures.json says from what); otherwise they are drawn for the page alone."""
    from mwurl_cli.face.drawing import draw, figures_source, warm_drawing

    refuse_checked(out, "report")
    check_target(out, "report")
    source = figures_source(run_dirs)
    figures = _drawn_figures(run_dirs[0] / "plots", source) if len(run_dirs) == 1 else []
    start = warm_drawing() if not figures else None
    with tempfile.TemporaryDirectory(prefix="mwurl-report-") as tmp:
        result = compare_runs(run_dirs, Path(tmp) / "comparison", figures=not figures)
        signals.check()
        if not figures:
            draw(result, Path(tmp) / "plots", "png", source, start)
            figures = _drawn_figures(Path(tmp) / "plots", source)
        page = _page(run_dirs, result, figures)
    signals.check()
    return write_output(out, lambda tmp: tmp.write_text(page, encoding="utf-8"), "report")


def _drawn_figures(plots: Path, source: str) -> list[Figure]:
    """The PNG figures a plots/ folder holds, in their order, with their captions, where its index says they were
    drawn from `source` and each one is there; else none."""
    from mwurl_cli.face.drawing import read_index

    index = read_index(plots)
    if index.get("source") != source:
        return []
    figures = []
    for e in index["figures"]:
        png = next((plots / name for name in e["files"] if str(name).endswith(".png")), None)
        if png is None or not png.is_file():
            return []
        figures.append(Figure(png, str(e.get("maze")), str(e.get("kind")), e.get("method"), str(e.get("caption"))))
    return figures


def _page(run_dirs: list[Path], result: CompareResult, figures: list[Figure]) -> str:
    names = ", ".join(d.name for d in run_dirs)
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>mwurl report: {_h(names)}</title><style>{STYLE}</style>",
        f"<script>{SCRIPT}</script></head><body>",
        f"<h1>mwurl report: {_h(names)}</h1>",
        f"<p class='meta'>made {time.strftime('%Y-%m-%d %H:%M:%S %Z')} by mwurl {__version__}; "
        "every number below is read from the folders' own files</p>",
        *(f"<p class='meta'>selected: {_h(line)}</p>" for line in result.report),
        *(f"<p class='meta'>note: {_h(note)}</p>" for note in result.notes),
        *_suite(result, figures),
        "<h2>Summary</h2>" if result.suite is None else "<h2>Each maze</h2>",
        _table(result.rows),
        f"<p class='meta'>{_h(LEGEND)}</p>",
        *_claims(result.claims),
        *_figures_by_maze(result, figures),
        *_methods(run_dirs, figures),
        _provenance(run_dirs),
        "</body></html>",
    ]
    return "\n".join(parts)


def _h(text: object) -> str:
    """Text from a folder (a name, a note, a config) as HTML: escaped, and every control character written as its
    escape (a U+202E in a name would turn the page's text around), line breaks kept for the page's <pre> blocks."""
    return html.escape("\n".join(printable(line) for line in str(text).split("\n")))


def _table(rows: list[dict[str, Any]]) -> str:
    """The summary as `mwurl compare` prints it: its columns, headers and numbers, the best of each column in bold
    and starred."""
    from mwurl_cli.face.table import COLUMNS, summary_cells

    head = "".join(f"<th>{_h(c.header)}</th>" for c in COLUMNS)
    body = [
        "<tr>" + "".join(f"<td><b>{_h(t)}</b></td>" if best else f"<td>{_h(t)}</td>" for t, best in row) + "</tr>"
        for row in summary_cells(rows)
    ]
    return f"<div class='scroll'><table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"


def _suite(result: CompareResult, figures: list[Figure]) -> list[str]:
    """A suite's aggregates across its mazes, as `mwurl compare` prints them, with what they mean, and its
    figures."""
    if result.suite is None:
        return []
    from mwurl_cli.face.table import SUITE_LEGEND, suite_cells

    headers, rows = suite_cells(result.suite)
    head = "".join(f"<th>{_h(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{_h(c)}</td>" for c in row) + "</tr>" for row in rows)
    return [
        f"<h2>Across the suite: {_h(result.suite.seeds)}</h2>",
        f"<div class='scroll'><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>",
        f"<p class='meta'>{_h(SUITE_LEGEND)}</p>",
        *(_figure(f) for f in figures if f.maze == "suite"),
    ]


def _claims(claims: list[Any]) -> list[str]:
    """The folders' claims, published beside mwurl's number with the rule (as `mwurl compare` prints them)."""
    if not claims:
        return []
    from mwurl_cli.face.table import claimed_text

    head = "".join(f"<th>{h}</th>" for h in ("claim", "source", "published", "mwurl", "seeds", "rule", ""))
    rows = []
    for m in claims:
        verdict = "holds" if m.holds else "-" if m.holds is None else "FAILS"
        cells = (
            m.claim["what"],
            m.claim["source"],
            m.published,
            claimed_text(m),
            m.seeds or "-",
            m.rule or m.note,
            verdict,
        )
        rows.append("<tr>" + "".join(f"<td>{_h(c)}</td>" for c in cells) + "</tr>")
    held = sum(m.holds is True for m in claims)
    return [
        "<h2>Claims</h2>",
        f"<div class='scroll'><table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table></div>",
        f"<p class='meta'>{held} of {len(claims)} claims hold by their rules: within k standard errors of mwurl's "
        "mean over seeds (or k standard deviations of one seed, for a source that is one run) plus the precision a "
        "figure is read to; an exact number within the published rounding; an ordering by more than k standard "
        "errors of the difference</p>",
    ]


#: Figures of a maze shown in its section; the others are a sweep's (their own section) or a method's (its own).
MAZE_KINDS = ("learning", "aggregates", "reliability", "policies")


def _figures_by_maze(result: CompareResult, figures: list[Figure]) -> list[str]:
    out = []
    for maze in dict.fromkeys([m.maze for m in result.mazes] + [f.maze for f in figures]):
        shown = [f for f in figures if f.maze == maze and f.kind in MAZE_KINDS and maze != "suite"]
        if shown:
            out.append(f"<h2>{_h(maze)}</h2>")
            out += [_figure(f) for f in shown]
    sweeps = [f for f in figures if f.kind in ("sensitivity", "heatmap")]
    if sweeps:
        out.append("<h2>Sweep</h2>")
        out += [_figure(f) for f in sweeps]
    return out


def _methods(run_dirs: list[Path], figures: list[Figure]) -> list[str]:
    """A section per method of the folders: its parameters as the config holds them, and its own figures (each
    under the method label that drew it, so that no figure is shown twice)."""
    out = ["<h2>Methods</h2>"]
    own = [f for f in figures if f.kind == "own"]
    seen: set[str] = set()
    for d in run_dirs:
        config = load_plain((d / "config.yaml").read_text(encoding="utf-8")) or {}
        for name, params in (config.get("methods") or {}).items():
            if name in seen:
                continue
            seen.add(name)
            out.append(f"<h3>{_h(name)}</h3>")
            out.append(f"<pre>{_h(yaml.safe_dump(params, sort_keys=False).strip())}</pre>")
            out += [_figure(f) for f in own if _label_of(f.method) == name]
    return out


def _label_of(label: str | None) -> str:
    """The method a figure's label names, without the folder it came from (`q-learning [A]`)."""
    return (label or "").split(" [")[0]


@dataclass(frozen=True)
class Figure:
    """A figure of the page: its PNG, what it is (figures.jobs: maze, kind, method label) and its caption."""

    path: Path
    maze: str
    kind: str
    method: str | None
    caption: str


def _figure(f: Figure) -> str:
    """A PNG embedded at the page's full width (its text then reads at its size on paper, or larger), with its
    caption."""
    data = base64.b64encode(f.path.read_bytes()).decode("ascii")
    return (
        f"<figure><img src='data:image/png;base64,{data}' alt='{_h(f.caption)}'>"
        f"<figcaption>{_h(f.caption)}</figcaption></figure>"
    )


def _provenance(run_dirs: list[Path]) -> str:
    """Versions, the machine, and per folder its command, timings, config and hashes, each as a table."""
    versions = {"mwurl": __version__, "python": platform.python_version()}
    for package in ("numpy", "numba", "matplotlib", "gymnasium", "distributed", "polars"):
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = "not installed"
    machine = {
        "platform": platform.platform(),
        "cores": os.cpu_count(),
        "host": platform.node(),
        "python": sys.executable,
    }
    out = ["<h2>Provenance</h2>", "<h3>This report</h3>", _facts({**versions, **machine})]
    for d in run_dirs:
        m = read_manifest(d)
        identity = m.get("identity", {})
        facts = {
            "folder": str(d),
            "command": m.get("command", ""),
            "status": m.get("status", ""),
            "written by": f"mwurl {m.get('version', '?')}",
            "started": m.get("started", ""),
            "finished": m.get("finished", ""),
            "wall seconds": m.get("wall_seconds", ""),
            "executor": _plain(m.get("executor", "")),
            "kernels": _plain(m.get("kernels", "")),
            "overrides": _plain(m.get("overrides", "")),
            "config sha256": identity.get("config_sha256", ""),
            **{f"maze {k} sha256": v for k, v in (identity.get("mazes") or {}).items()},
            "environments": _plain(m.get("environments", "")),
        }
        out += [f"<h3>{_h(d.name)}</h3>", _facts(facts)]
        out.append(f"<pre>{_h((d / 'config.yaml').read_text(encoding='utf-8'))}</pre>")
    return "\n".join(out)


def _facts(facts: dict[str, Any]) -> str:
    """A table of name and value, one row each, empty values left out."""
    cell = "<td style='text-align:left;white-space:normal'>"
    rows = "".join(
        f"<tr><th>{_h(k)}</th>{cell}{_h(str(v))}</td></tr>" for k, v in facts.items() if v not in ("", {}, [], None)
    )
    return f"<div class='scroll'><table>{rows}</table></div>"


def _plain(value: Any) -> str:
    """A manifest's value as a person reads it: `kind processes, workers 2` for {'kind': 'processes', 'workers': 2},
    a list joined by commas."""
    if isinstance(value, dict):
        return ", ".join(f"{k} {_plain(v)}" for k, v in value.items())
    if isinstance(value, list):
        return ", ".join(_plain(v) for v in value)
    return "" if value is None else str(value)
