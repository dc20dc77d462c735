"""`mwurl status` and `mwurl ls`: results folders read as they are, live, interrupted or finished, without taking
their lock or changing a byte (the manifest, the progress record the writer keeps, the owner's lock file)."""

from __future__ import annotations

import csv
import io
import json
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.integrity import LOCK, check_manifest, manifest_path
from mwurl_cli.folder.progress import read_progress, writer_alive
from mwurl_cli.folder.results import read_manifest

#: Exit codes, as `mwurl check`'s: 0 running or complete, 1 stopped (resumable), 2 not a sound folder.
CODES = {"running": 0, "complete": 0, "interrupted": 1, "failed": 1, "stopped": 1}


@dataclass
class Status:
    """A results folder as status shows it."""

    run_dir: Path
    state: str  # running, complete, interrupted, failed, stopped (its writer is gone without marking it)
    manifest: dict[str, Any]
    record: dict[str, Any] | None
    notes: list[str] = field(default_factory=list)

    @property
    def code(self) -> int:
        return CODES[self.state]

    @property
    def config(self) -> dict[str, Any]:
        return self.manifest.get("identity", {}).get("config", {}) or {}


def status_of(run_dir: Path) -> Status:
    """Read a folder's state; a folder that is no sound results folder is one MwurlError (exit 2)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise MwurlError(f"{run_dir}: {'not a folder' if run_dir.exists() else 'no such results folder'}")
    manifest = check_manifest(manifest_path(run_dir), read_manifest(run_dir))
    record, why = read_progress(run_dir)
    state, notes = manifest["status"], []
    if state == "running":
        alive = writer_alive(record) if record else _lock_alive(run_dir)
        if alive is False:
            state = "stopped"
            notes.append("its process is gone and did not mark the folder (a kill or a power cut): it is resumable")
        elif alive is None and record:
            age = time.time() - record.get("updated", 0)
            notes.append(f"written by {record.get('host')}, which this machine cannot see; last update {age:.0f} s ago")
        if why and alive is not False:
            notes.append(f"{why}: the state is the manifest's")
    elif record and record.get("status") == "running":
        notes.append("the progress record is stale (the manifest says the run ended); the manifest wins")
    return Status(run_dir, state, manifest, record, notes)


def _lock_alive(run_dir: Path) -> bool | None:
    """Whether the process named in the folder's lock file still runs (read, never locked)."""
    try:
        owner = json.loads((run_dir / LOCK).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return writer_alive({"pid": owner.get("pid"), "host": owner.get("host")})


def lines_of(s: Status) -> list[str]:
    """The status as lines of text: the state and command, tasks per stage, episodes and rows, time, the last
    event and any failure, a sweep's best points, and what to do next."""
    m, r = s.manifest, s.record or {}
    out = [f"{s.run_dir}: {s.state}", f"  command: {m.get('command') or '-'}"]
    stages = r.get("stages") or _stages_of(m)
    for stage, c in stages.items():
        what = "" if stage == "run" else f"{stage}: "
        out.append(
            f"  {what}tasks {c['finished']} finished, {c.get('running', 0)} running, {c.get('left', 0)} left of "
            f"{c['total']}"
        )
    episodes = r.get("episodes")
    if episodes:
        out.append(f"  episodes {episodes['done']:,} of {episodes['total']:,}")
    rows = sum(sum(t.get("rows", {}).values()) for t in m.get("tasks", {}).values())
    out.append(f"  rows of finished tasks: {rows:,}")
    out.append(f"  time: {_time_line(s)}")
    if r.get("last"):
        out.append(f"  last: {r['last']}")
    if r.get("failure"):
        out.append(f"  failure: {r['failure']}")
    for b in r.get("best", []):
        out.append(
            f"  best so far: {b['maze']}, {b['method']}: point {b['point']} ({b['values']}), {b['metric']} "
            f"{b['score']:.4g} over {b['seeds']} tuning seed(s)"
        )
    out += [f"  note: {n}" for n in s.notes]
    if s.code == 1:
        out.append(f"  resume with: mwurl resume {shlex.quote(str(s.run_dir))}")
    return out


def _stages_of(manifest: dict[str, Any]) -> dict[str, dict[str, int]]:
    """Without a progress record (an earlier folder): the finished tasks the manifest lists."""
    return {"run": {"total": len(manifest.get("tasks", {})), "finished": len(manifest.get("tasks", {}))}}


def _time_line(s: Status) -> str:
    m, r = s.manifest, s.record or {}
    if s.state == "complete" and "wall_seconds" in m:
        return f"started {m.get('started', '?')}, took {_duration(m['wall_seconds'])}"
    elapsed = r.get("elapsed")
    if elapsed is None:
        return f"started {m.get('started', '?')}"
    if s.state == "running":
        elapsed += max(0.0, time.time() - r.get("updated", time.time()))
        eta = r.get("eta")
        left = f", about {_duration(eta)} left" if eta is not None else ", time left not known yet"
        return f"started {m.get('started', '?')}, running for {_duration(elapsed)}{left}"
    return f"started {m.get('started', '?')}, stopped after {_duration(elapsed)}"


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    mnt, sec = divmod(rest, 60)
    return f"{h} h {mnt:02d} min" if h else f"{mnt} min {sec:02d} s" if mnt else f"{sec} s"


def watch(run_dir: Path, every: float = 1.0) -> int:
    """Refresh the status (a rich live display) until the run is no longer running; its exit code."""
    from rich.live import Live
    from rich.text import Text

    from mwurl_cli import signals

    s = status_of(run_dir)
    with Live(Text("\n".join(lines_of(s))), refresh_per_second=4, transient=False) as live:
        while s.state == "running":
            with signals.interruptible():
                time.sleep(every)
            s = status_of(run_dir)
            live.update(Text("\n".join(lines_of(s))))
    return s.code


#: The columns of `mwurl ls`.
COLUMNS = ("name", "status", "started", "config", "overrides", "methods", "mazes", "seeds", "episodes", "size")


def listing(base: Path, state: str | None = None, sort: str = "started") -> list[dict[str, Any]]:
    """One row per results folder under `base` (COLUMNS), those of status `state` alone where given; a folder that
    does not read is listed as damaged."""
    if not base.is_dir():
        raise MwurlError(f"{base}: no such folder of results")
    rows = []
    for folder in sorted(p for p in base.iterdir() if p.is_dir() and (p / "manifest.json").exists()):
        rows.append(_row(folder))
    if state:
        rows = [r for r in rows if r["status"] == state]
    if sort not in COLUMNS:
        raise MwurlError(f"--sort {sort}: sort by one of {', '.join(COLUMNS)}")
    return sorted(rows, key=lambda r: (r[sort] is None, r[sort]), reverse=sort in ("started", "size"))


def _row(folder: Path) -> dict[str, Any]:
    size = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
    try:
        s = status_of(folder)
    except MwurlError:
        return dict.fromkeys(COLUMNS, "") | {"name": folder.name, "status": "damaged", "size": size}
    config = s.config
    return {
        "name": folder.name,
        "status": s.state,
        "started": s.manifest.get("started", ""),
        "config": config.get("name", ""),
        "overrides": _overrides(s.manifest.get("overrides", {})),
        "methods": " ".join(config.get("methods", {})),
        "mazes": " ".join(
            Path(str(m)).stem if not str(m).startswith("gym:") else str(m) for m in config.get("mazes", [])
        ),
        "seeds": len(config.get("seeds", [])),
        "episodes": config.get("episodes", ""),
        "size": size,
    }


def _overrides(record: dict[str, Any]) -> str:
    """The command line's changes as they were given: --set k=v --sweep k=v1,v2 --seeds 3 ..."""
    parts = []
    for key, value in record.items():
        for item in value if isinstance(value, list) else [value]:
            parts.append(f"--{key} {item}")
    return " ".join(parts)


def render_listing(rows: list[dict[str, Any]], fmt: str) -> str:
    """The listing as a table (for a terminal), CSV or JSON."""
    if fmt == "json":
        return json.dumps(rows, indent=1)
    if fmt == "csv":
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        return buf.getvalue()
    return ""


def print_listing(rows: list[dict[str, Any]]) -> None:
    """The listing as a table, one line per folder: long lists shortened (every name is in --format csv)."""
    import sys

    from rich.console import Console
    from rich.table import Table

    table = Table(title_justify="left", box=None, pad_edge=False)
    keep = {"name": None, "status": 11, "started": 16, "seeds": 5, "episodes": 8, "size": 9}
    for column in COLUMNS:
        right = column in ("seeds", "episodes", "size")
        table.add_column(
            column, justify="right" if right else "left", no_wrap=True, overflow="ellipsis", min_width=keep.get(column)
        )
    for r in rows:
        table.add_row(*(_cell(c, r[c]) for c in COLUMNS))
    Console(width=None if sys.stdout.isatty() else 250).print(table)


def _cell(column: str, value: Any) -> str:
    if column == "size":
        return _human(value)
    if column == "started":
        return str(value)[:16].replace("T", " ")
    if column in ("methods", "mazes"):
        names = str(value).split()
        return " ".join(names) if len(names) <= 2 else f"{len(names)}: {names[0]}, ..."
    return str(value)


def _human(size: Any) -> str:
    if not isinstance(size, int):
        return str(size)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024
    return str(size)
