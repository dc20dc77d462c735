"""`mwurl status` and `mwurl ls`: results folders read as they are, live, interrupted or finished, without taking
their lock or changing a byte (the manifest, the progress record the writer keeps, the owner's lock file)."""

from __future__ import annotations

import csv
import io
import json
import math
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import typer

from mwurl_cli.errors import MwurlError, printable
from mwurl_cli.files import read_json
from mwurl_cli.folder.journal import recorded
from mwurl_cli.folder.lock import LOCK, check_lock_file
from mwurl_cli.folder.manifest import check_identity, check_manifest, manifest_path, read_manifest
from mwurl_cli.folder.progress import freshness, read_progress, writer_alive

#: Exit codes, as `mwurl check`'s: 0 running or complete, 1 stopped (resumable), 2 not a sound folder.
CODES = {"running": 0, "complete": 0, "interrupted": 1, "failed": 1, "stopped": 1, "stale": 1}


@dataclass
class Status:
    """A results folder as status shows it."""

    run_dir: Path
    #: running, complete, interrupted, failed; stopped (its writer is gone without marking it) or stale (its record
    #: names another host and has not been updated for a while)
    state: str
    manifest: dict[str, Any]
    record: dict[str, Any] | None
    notes: list[str] = field(default_factory=list)

    @property
    def code(self) -> int:
        return CODES[self.state]

    @property
    def config(self) -> dict[str, Any]:
        config = self.manifest.get("identity", {}).get("config", {})
        return config if isinstance(config, dict) else {}


def status_of(run_dir: Path) -> Status:
    """Read a folder's state without reading its rows: its lock file, manifest, config and mazes are checked as
    `mwurl check` checks them, and a finished folder's files against the sizes its run left them at, so that status
    never calls sound a folder that check calls damaged for any of these. A folder that is no sound results folder
    is one MwurlError (exit 2)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise MwurlError(f"{run_dir}: {'not a folder' if run_dir.exists() else 'no such results folder'}")
    check_lock_file(run_dir)
    manifest = check_manifest(manifest_path(run_dir), read_manifest(run_dir))
    check_identity(run_dir, manifest["identity"])
    record, why = read_progress(run_dir)
    state, notes = manifest["status"], []
    if state == "running":
        fresh, note = freshness(record) if record else (_lock_alive(run_dir) is not False, None)
        if not fresh:
            state = "stale" if record and writer_alive(record) is None else "stopped"
            note = note or "its process is gone and did not mark the folder (a kill or a power cut)"
            notes.append(f"{note}: it is resumable")
        elif note:
            notes.append(note)
        if why:
            notes.append(f"{why}: the state is the manifest's")
    else:
        notes.append(_sizes_note(run_dir, manifest))
        if record and record.get("status") == "running":
            notes.append("the progress record is stale (the manifest says the run ended); the manifest wins")
    return Status(run_dir, state, manifest, record, notes)


def _sizes_note(run_dir: Path, manifest: dict[str, Any]) -> str:
    """A finished folder's CSVs against the sizes its run left them at: one MwurlError where one differs (as `mwurl
    check` would refuse it), else the note that the rows themselves were not read."""
    sizes = manifest.get("sizes")
    check = f"mwurl check {shlex.quote(str(run_dir))} reads every row"
    if not isinstance(sizes, dict):
        return f"this folder records no file sizes, so its files were not compared; {check}"
    for name, size in sizes.items():
        try:
            now = (run_dir / name).stat().st_size
        except OSError:
            now = None
        if now != size:
            found = "is missing" if now is None else f"holds {now:,} bytes"
            raise MwurlError(
                f"{run_dir / name}: {found} where the run left {size:,}; the folder was changed since: {check} "
                "and names the line"
            )
    return f"every file is the size the run left it (its rows were not read: {check})"


def _lock_alive(run_dir: Path) -> bool | None:
    """Whether the process named in the folder's lock file still runs (read, never locked)."""
    try:
        owner = read_json(run_dir / LOCK, 1 << 16)
    except (OSError, ValueError):
        return False
    if not isinstance(owner, dict):
        return False
    return writer_alive({"pid": owner.get("pid"), "host": owner.get("host")})


def lines_of(s: Status) -> list[str]:
    """The status as lines of plain text (every control character from the folder written as its escape): the state
    and command, tasks per stage, episodes and rows, time, the last event and any failure, a sweep's best points,
    and what to do next. A folder that is not running has no task running: those are counted as left."""
    m, r = s.manifest, s.record or {}
    out = [f"{s.run_dir}: {s.state}", f"  command: {_text(m, 'command') or '-'}"]
    for stage, c in (r.get("stages") or _stages_of(m)).items():
        what = "" if stage == "run" else f"{stage}: "
        running, left = c.get("running", 0), c.get("left", 0)
        if s.state != "running":
            running, left = 0, left + running
        out.append(f"  {what}tasks {c['finished']} finished, {running} running, {left} left of {c['total']}")
    episodes = r.get("episodes")
    if episodes:
        out.append(f"  episodes {episodes['done']:,} of {episodes['total']:,}")
    out.append(f"  rows of finished tasks: {recorded(m)[1]:,}")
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
    return [printable(line) for line in out]


def _count(seeds: Any) -> int:
    """A config's seeds as a count: written as their count (0 .. N-1) or as a list."""
    return seeds if type(seeds) is int else len(seeds) if isinstance(seeds, list) else 0


def _text(m: dict[str, Any], key: str) -> str:
    """A manifest's text field, or "" where it holds none (a manifest is checked for its shape, not every type)."""
    value = m.get(key)
    return value if isinstance(value, str) else ""


def _stages_of(manifest: dict[str, Any]) -> dict[str, dict[str, int]]:
    """Without a progress record (an earlier folder): the finished tasks the manifest records."""
    finished = recorded(manifest)[0]
    return {"run": {"total": finished, "finished": finished}}


def _time_line(s: Status) -> str:
    m, r = s.manifest, s.record or {}
    started, wall = _text(m, "started") or "?", m.get("wall_seconds")
    if s.state == "complete" and isinstance(wall, (int, float)) and math.isfinite(wall):
        return f"started {started}, took {_duration(wall)}"
    elapsed = r.get("elapsed")
    if elapsed is None:
        return f"started {started}"
    if s.state == "running":
        elapsed += max(0.0, time.time() - r.get("updated", time.time()))
        eta = r.get("eta")
        phase = r.get("phase") or "time left not known yet"  # phase: what the run does before its first task
        left = f", about {_duration(eta)} left" if eta is not None else f", {phase}"
        return f"started {started}, running for {_duration(elapsed)}{left}"
    return f"started {started}, stopped after {_duration(elapsed)}"


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    mnt, sec = divmod(rest, 60)
    return f"{h} h {mnt:02d} min" if h else f"{mnt} min {sec:02d} s" if mnt else f"{sec} s"


def watch(run_dir: Path, every: float = 1.0) -> int:
    """Refresh the status (a rich live display) until the run is no longer running (it ended, its writer is gone,
    or its record went stale); its exit code. A signal ends the watch, never the run: one line, 130 or 143."""
    import sys

    from rich.live import Live
    from rich.text import Text

    from mwurl_cli import signals

    s = status_of(run_dir)
    try:
        if not sys.stdout.isatty():  # a file or a pipe gets the status as it ends, in plain lines
            while s.state == "running":
                with signals.interruptible():
                    time.sleep(every)
                s = status_of(run_dir)
            typer.echo("\n".join(lines_of(s)))
            return s.code
        with Live(Text("\n".join(lines_of(s))), refresh_per_second=4, transient=False) as live:
            while s.state == "running":
                with signals.interruptible():
                    time.sleep(every)
                s = status_of(run_dir)
                live.update(Text("\n".join(lines_of(s))))
    except signals.Stop as e:
        sys.stderr.write(printable(f"stopped watching {run_dir}; the run goes on as it was") + "\n")
        return signals.exit_code(e.signum)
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
    """A folder's line of the listing; one that does not read as a sound results folder is listed as damaged,
    whatever is wrong with it (a listing goes on past it)."""
    size = _size(folder)
    try:
        s = status_of(folder)
        config = s.config
        return {
            "name": folder.name,
            "status": s.state,
            "started": _text(s.manifest, "started"),
            "config": str(config.get("name", "")),
            "overrides": _overrides(s.manifest.get("overrides", {})),
            "methods": " ".join(map(str, config.get("methods", {}))),
            "mazes": " ".join(_maze_names(config.get("mazes", []))),
            "seeds": _count(config.get("seeds", [])),
            "episodes": config.get("episodes", ""),
            "size": size,
        }
    except Exception:  # noqa: BLE001 - any folder that does not read is one line "damaged"; the listing goes on
        return dict.fromkeys(COLUMNS, "") | {"name": folder.name, "status": "damaged", "size": size}


def _maze_names(entries: list[Any]) -> list[str]:
    """The mazes a folder's config names: a file's stem, a gym: id as it is, a family entry's generated mazes."""
    from mwurl_cli.config.suite import family_of

    names = []
    for entry in entries:
        if isinstance(entry, dict):
            names += family_of(entry, "mazes").names()
        else:
            names.append(str(entry) if str(entry).startswith("gym:") else Path(str(entry)).stem)
    return names


def _size(folder: Path) -> int:
    total = 0
    for p in folder.rglob("*"):
        try:
            total += p.stat().st_size if p.is_file() else 0
        except OSError:
            continue
    return total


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


#: The listing's columns in the order they are kept when the terminal is narrow (name is never cut or dropped).
PRIORITY = ("name", "status", "started", "seeds", "episodes", "size", "config", "methods", "mazes", "overrides")
#: The widest a long text cell is shown (the whole is in --format csv or json).
TEXT_WIDTH = {"config": 24, "methods": 32, "mazes": 32, "overrides": 40}
RIGHT = ("seeds", "episodes", "size")


def print_listing(rows: list[dict[str, Any]], width: int | None = None) -> None:
    """The listing as a table, one line per folder, in as many whole columns as the width holds, most useful first:
    a folder's name is never cut (it is what one copies), long lists are shortened, and the columns left out are
    named (every one is in --format csv)."""
    cells = [{c: printable(_cell(c, r[c])) for c in COLUMNS} for r in rows]
    widths = {c: max([len(c), *(len(x[c]) for x in cells)]) for c in COLUMNS}
    width = width or _width()
    kept, used = [], -2
    for column in PRIORITY:
        if column == "name" or used + 2 + widths[column] <= width:
            kept.append(column)
            used += 2 + widths[column]
    shown = [c for c in COLUMNS if c in kept]
    for line in [dict(zip(COLUMNS, COLUMNS, strict=True)), *cells]:
        parts = [line[c].rjust(widths[c]) if c in RIGHT else line[c].ljust(widths[c]) for c in shown]
        typer.echo("  ".join(parts).rstrip())
    left = [c for c in COLUMNS if c not in kept]
    if left and rows:
        typer.echo(f"({len(left)} columns left out at this width: {', '.join(left)}; mwurl ls --format csv has all)")


def _width() -> int:
    """The terminal's width (COLUMNS where set, as for a pipe); a pipe without COLUMNS gets every column."""
    import os
    import shutil
    import sys

    if sys.stdout.isatty() or os.environ.get("COLUMNS"):
        return shutil.get_terminal_size().columns
    return 10_000


def _cell(column: str, value: Any) -> str:
    if column == "size":
        return _human(value)
    if column == "started":
        return str(value)[:16].replace("T", " ")
    text = str(value)
    if column in ("methods", "mazes"):
        names = text.split()
        text = " ".join(names) if len(names) <= 2 else f"{len(names)}: {names[0]}, ..."
    limit = TEXT_WIDTH.get(column)
    return text if limit is None or len(text) <= limit else text[: limit - 3] + "..."


def _human(size: Any) -> str:
    if not isinstance(size, int):
        return str(size)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024
    return str(size)
