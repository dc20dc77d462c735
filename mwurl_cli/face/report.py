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
from pathlib import Path
from typing import Any

import yaml

from mwurl_cli import __version__, signals
from mwurl_cli.analysis.compare import CompareResult, compare_runs
from mwurl_cli.errors import printable
from mwurl_cli.files import check_target, write_output
from mwurl_cli.folder.manifest import read_manifest
from mwurl_cli.folder.outputs import refuse_checked
from mwurl_cli.params import load_plain

#: Columns of the page's summary table: (summary.csv column, header, digits).
TABLE = (
    ("maze", "maze", None),
    ("method", "method", None),
    ("final_return", "final return", 4),
    ("final_return_lo", "95% CI low", 4),
    ("final_return_hi", "95% CI high", 4),
    ("value", "exact value", 4),
    ("optimal", "optimal", 4),
    ("gap", "gap", 3),
    ("success", "success", 3),
    ("episodes_to_5pct", "episodes to 5%", 3),
    ("p_vs_best", "p vs best", 2),
    ("seeds", "seeds", None),
)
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
    results folder checks, a folder, a FIFO or a device is refused before any work."""
    from mwurl_cli.face.drawing import draw

    refuse_checked(out, "report")
    check_target(out, "report")
    with tempfile.TemporaryDirectory(prefix="mwurl-report-") as tmp:
        result = compare_runs(run_dirs, Path(tmp) / "comparison")
        signals.check()
        figures = draw(result, Path(tmp) / "plots", "png")
        page = _page(run_dirs, result, figures)
    signals.check()
    return write_output(out, lambda tmp: tmp.write_text(page, encoding="utf-8"), "report")


def _page(run_dirs: list[Path], result: CompareResult, figures: list[Path]) -> str:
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
        "<h2>Summary</h2>",
        _table(result.rows),
        "<p class='meta'>final return: mean over seeds of the last 10% of episodes with its 95% percentile-bootstrap "
        "interval; exact value, gap, success: of the deployed policy at the last evaluation point, computed exactly; "
        "episodes to 5%: median episodes until the gap is within 5% of |optimal|; best method: the highest mean exact "
        "value of the deployed policy, every method within 1e-9 of it best too; p vs best: two-sided Mann-Whitney U "
        "on the seeds' deployed values, against the first best in the table's order</p>",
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
    head = "".join(f"<th>{_h(h)}</th>" for _, h, _ in TABLE)
    body = []
    for r in rows:
        cells = []
        for key, _, digits in TABLE:
            value = r.get(key, "")
            text = f"{value:.{digits}g}" if digits and isinstance(value, float) else str(value)
            text = {"inf": "never", "nan": "-"}.get(text, text)
            cells.append(f"<td>{_h(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<div class='scroll'><table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"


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


#: The comparison's figures of a maze, in the page's order, with what each shows.
SHOWN = (
    ("learning", "return per episode, exact value and exact success probability of the deployed policy"),
    ("aggregates", "interval estimates of the final exact value: median, IQM, mean, and the exact optimality gap"),
    (
        "reliability",
        "performance profile (the fraction of seeds whose final exact value is above each threshold), "
        "probability of improvement of the best method over each other one, and sample efficiency (the IQM of the "
        "exact value against episodes)",
    ),
    ("policies", "final policies on exact state values, one colour scale"),
)


def _figures_by_maze(result: CompareResult, figures: list[Path]) -> list[str]:
    out = []
    by_name = {p.stem: p for p in figures}
    for m in result.mazes:
        out.append(f"<h2>{_h(m.maze)}</h2>")
        for suffix, caption in SHOWN:
            path = by_name.get(f"{m.maze}-{suffix}")
            if path is not None:
                out.append(_figure(path, f"{m.maze}: {caption}"))
    sweeps = [p for p in figures if "-sweep-" in p.stem or p.stem.endswith("-heatmap")]
    if sweeps:
        out.append("<h2>Sweep</h2>")
        out += [_figure(p, p.stem.replace("-", " ")) for p in sweeps]
    return out


def _methods(run_dirs: list[Path], figures: list[Path]) -> list[str]:
    """A section per method of the folders: its parameters as the config holds them, and its own figures."""
    out = ["<h2>Methods</h2>"]
    seen: set[str] = set()
    for d in run_dirs:
        config = load_plain((d / "config.yaml").read_text(encoding="utf-8")) or {}
        for name, params in (config.get("methods") or {}).items():
            if name in seen:
                continue
            seen.add(name)
            own = [p for p in figures if f"-{_slug(name)}-" in p.stem]
            out.append(f"<h3>{_h(name)}</h3>")
            out.append(f"<pre>{_h(yaml.safe_dump(params, sort_keys=False).strip())}</pre>")
            out += [_figure(p, p.stem.replace("-", " ")) for p in own]
    return out


def _slug(label: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in label).strip("-")


def _figure(path: Path, caption: str) -> str:
    """A PNG embedded at its size on paper (its pixels at 200 dpi, as CSS pixels at 96 to the inch), never wider
    than the page."""
    raw = path.read_bytes()
    width = int.from_bytes(raw[16:20], "big") * 96 // 200  # the IHDR chunk's width
    data = base64.b64encode(raw).decode("ascii")
    return (
        f"<figure><img src='data:image/png;base64,{data}' alt='{_h(caption)}' style='width:{width}px'>"
        f"<figcaption>{_h(caption)}</figcaption></figure>"
    )


def _provenance(run_dirs: list[Path]) -> str:
    """Versions, the machine, and per folder its command, timings, config and hashes."""
    versions = {"mwurl": __version__, "python": platform.python_version()}
    for package in ("numpy", "numba", "matplotlib", "gymnasium", "distributed", "polars"):
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = "not installed"
    machine = f"{platform.platform()}, {os.cpu_count()} cores, {platform.node()}; python {sys.executable}"
    out = ["<h2>Provenance</h2>", "<p>this report: " + _h(", ".join(f"{k} {v}" for k, v in versions.items()))]
    out.append(f"; {_h(machine)}</p>")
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
            "executor": m.get("executor", ""),
            "kernels": m.get("kernels", ""),
            "overrides": m.get("overrides", ""),
            "config sha256": identity.get("config_sha256", ""),
            "mazes sha256": identity.get("mazes", {}),
            "environments": m.get("environments", ""),
        }
        cell = "<td style='text-align:left;white-space:normal'>"
        rows = "".join(
            f"<tr><th>{_h(k)}</th>{cell}{_h(str(v))}</td></tr>" for k, v in facts.items() if v not in ("", {}, None)
        )
        out.append(f"<h3>{_h(d.name)}</h3><div class='scroll'><table>{rows}</table></div>")
        out.append(f"<pre>{_h((d / 'config.yaml').read_text(encoding='utf-8'))}</pre>")
    return "\n".join(out)
