"""tasks.journal: the record of finished tasks, one line each, appended by the writer as each task ends.

A line is ``<link> <json>``: the JSON object holds the task's label, its rows per file and their SHA-256, and its
timing; the link is the first 32 hex digits of SHA-256(previous link + " " + json), the first line's previous link
being the SHA-256 of the folder's config file. So each line vouches for every line before it and for the folder it
belongs to: a line edited, cut, dropped, reordered, duplicated or copied from another folder breaks the chain at
that line. The manifest records the journal's length and last link whenever it is written (at most once a second,
and when the run ends): a finished run's journal must end exactly there; an unfinished run's may go on past it
with whole lines the chain vouches for (tasks that ended after the manifest's last write), and its last line may be
cut short by a kill (dropped by resume: that task runs again). Appending a line costs the same whatever the number
of tasks before it.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mwurl_cli.errors import MwurlError
from mwurl_cli.files import write_atomic
from mwurl_cli.folder.manifest import is_counts, is_digests

JOURNAL = "tasks.journal"
#: The most of one line a reader takes (a task's line is a few hundred bytes).
LINE_BYTES = 1 << 16


def first_link(config_sha256: str) -> str:
    """The link before the first line: the folder's own (its config file's hash)."""
    return config_sha256[:32]


def link(previous: str, body: str) -> str:
    return hashlib.sha256(f"{previous} {body}".encode()).hexdigest()[:32]


def line_body(label: str, rows: dict[str, int], digests: dict[str, str], timing: dict[str, Any]) -> str:
    """A task's record as its line holds it (after the link)."""
    return json.dumps({"task": label, "rows": rows, "sha256": digests, **timing}, separators=(",", ":"))


class JournalWriter:
    """The journal appended by the one writer: each finished task's line written and flushed at once."""

    def __init__(self, run_dir: Path, start: str, lines: int = 0, rows: int = 0):
        self.path, self.link, self.lines, self.rows = Path(run_dir) / JOURNAL, start, lines, rows
        self._file = open(self.path, "a", encoding="utf-8", newline="")

    def append(self, label: str, rows: dict[str, int], digests: dict[str, str], timing: dict[str, Any]) -> None:
        body = line_body(label, rows, digests, timing)
        line_link = link(self.link, body)
        self._file.write(f"{line_link} {body}\n")
        self._file.flush()
        self.link, self.lines, self.rows = line_link, self.lines + 1, self.rows + sum(rows.values())

    def sync(self) -> None:
        """Put the lines appended so far on the disk (before the manifest records their number); closed, they are."""
        if not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())

    def record(self) -> dict[str, Any]:
        """What the manifest keeps of the journal: its length, its last link and the rows its tasks wrote."""
        return {"lines": self.lines, "link": self.link, "rows": self.rows}

    def close(self) -> None:
        try:
            self.sync()
        finally:
            self._file.close()


class Finished:
    """A finished task's record as read back, in about 300 bytes whatever the task: its rows per file (one mapping
    shared by every task with the same counts: read-only), the SHA-256 of each file's rows (as bytes), its
    environment steps and compute seconds (what the summary's speed is made of)."""

    __slots__ = ("rows", "_names", "_digests", "steps", "seconds")

    def __init__(self, entry: dict[str, Any], shared: dict[Any, Any]):
        rows, digests = entry.get("rows", {}), entry.get("sha256", {})
        if not (is_counts(rows) and is_digests(digests)):  # a folder of an earlier mwurl: only its timing is read
            rows, digests = {}, {}
        self.rows: dict[str, int] = shared.setdefault(("rows", *sorted(rows.items())), dict(rows))
        self._names: tuple[str, ...] = shared.setdefault(("names", *sorted(digests)), tuple(sorted(digests)))
        self._digests = b"".join(bytes.fromhex(digests[n]) for n in self._names)
        self.steps, self.seconds = float(entry.get("steps", 0)), float(entry.get("seconds", 0))

    def digest(self, name: str) -> str | None:
        """The SHA-256 (hex) of the task's rows of file `name`, or None where it wrote none."""
        if name not in self._names:
            return None
        i = self._names.index(name) * 32
        return self._digests[i : i + 32].hex()

    @property
    def sha256(self) -> dict[str, str]:
        return {name: self._digests[32 * i : 32 * i + 32].hex() for i, name in enumerate(self._names)}

    def entry(self) -> dict[str, Any]:
        """The record as a journal line holds it (its timing reduced to steps and seconds)."""
        return {"rows": dict(self.rows), "sha256": self.sha256, "steps": self.steps, "seconds": self.seconds}


@dataclass
class Journal:
    """A journal read back and verified: each finished task's record by label, in the order they finished;
    `recorded` of them vouched for by the manifest; `cut` bytes of a last line cut short."""

    tasks: dict[str, Finished] = field(default_factory=dict)
    recorded: int = 0
    link: str = ""
    rows: int = 0
    cut: int = 0
    size: int = 0  # bytes of whole lines


def finished_tasks(run_dir: Path, manifest: dict[str, Any], labels: set[str] | None = None) -> Journal:
    """A checked manifest's finished tasks: its journal read and verified (see `read_journal`), or the list that a
    manifest of folder format 3 holds."""
    if manifest["format"] == 3:
        shared: dict[Any, Any] = {}
        tasks = {label: Finished(entry, shared) for label, entry in manifest["tasks"].items()}
        return Journal(tasks, len(tasks), rows=sum(sum(t.rows.values()) for t in tasks.values()))
    start = first_link(str(manifest["identity"].get("config_sha256", "")))
    return read_journal(run_dir, manifest["journal"], start, manifest["status"] == "complete", labels)


def recorded(manifest: dict[str, Any]) -> tuple[int, int]:
    """(finished tasks, their rows) as a checked manifest records them, without reading the journal: as far as the
    manifest's last write (a running folder's journal may be a second ahead)."""
    if manifest["format"] == 3:
        tasks = manifest["tasks"].values()
        return len(tasks), sum(sum(t["rows"].values()) for t in tasks)
    return manifest["journal"]["lines"], manifest["journal"]["rows"]


def read_journal(
    run_dir: Path, record: dict[str, Any], start: str, complete: bool, labels: set[str] | None = None
) -> Journal:
    """The folder's journal, every line checked against the chain, the manifest's record and (where given) the
    planned `labels`; the first thing wrong raises MwurlError naming the line."""
    path = Path(run_dir) / JOURNAL
    out, shared = Journal(recorded=record["lines"], link=start), {}
    if not path.is_file():
        if record["lines"]:
            raise MwurlError(f"{path}: missing, but the manifest records {record['lines']} finished tasks in it")
        return out
    with open(path, "rb") as f:
        for number, raw in enumerate(f, start=1):
            if not raw.endswith(b"\n"):
                out.cut = len(raw)
                break
            out.link = _line(path, number, raw, out, labels, shared)
            out.size += len(raw)
            if number == record["lines"] and out.link != record["link"]:
                raise _bad(path, number, "is not the line the manifest records as the last it counted")
    whole = len(out.tasks)
    if whole < record["lines"]:
        raise MwurlError(
            f"{path}: {whole} whole lines where the manifest records {record['lines']}; lines were cut from the "
            "journal: restore it, or start a new run"
        )
    if complete and (whole > record["lines"] or out.cut):
        what = f"{whole - record['lines']} lines more" if whole > record["lines"] else "a last line cut short"
        raise _bad(path, record["lines"] + 1, f"in a complete run: {what} than the manifest records")
    return out


def _line(path: Path, number: int, raw: bytes, out: Journal, labels: set[str] | None, shared: dict) -> str:
    """Check one whole line and add its task to `out`; returns its link."""
    if len(raw) > LINE_BYTES:
        raise _bad(path, number, f"is longer than {LINE_BYTES} bytes")
    try:
        text = raw[:-1].decode("utf-8")
    except UnicodeDecodeError:
        raise _bad(path, number, "is not UTF-8") from None
    line_link, _, body = text.partition(" ")
    if link(out.link, body) != line_link:
        raise _bad(path, number, "does not follow from the line before it (edited, reordered, dropped or copied)")
    try:
        entry = json.loads(body)
        label, rows, digests = entry["task"], entry["rows"], entry["sha256"]
    except (ValueError, KeyError, TypeError):
        raise _bad(path, number, "is not a task's record") from None
    if not (isinstance(label, str) and is_counts(rows) and is_digests(digests)):
        raise _bad(path, number, "is not a task's record")
    if label in out.tasks:
        raise _bad(path, number, f"records {label} a second time")
    if labels is not None and label not in labels:
        raise _bad(path, number, f"records {label}, which the run's config does not plan")
    out.tasks[label] = Finished(entry, shared)
    out.rows += sum(rows.values())
    return line_link


def _bad(path: Path, number: int, why: str) -> MwurlError:
    return MwurlError(
        f"{path}:{number}: the line {why}; the journal was damaged or edited: restore it, or start a new run"
    )


def cut_to(run_dir: Path, journal: Journal) -> None:
    """Drop a last line cut short by a kill, so that the next line a resume appends starts a line of its own."""
    if journal.cut:
        os.truncate(Path(run_dir) / JOURNAL, journal.size)


def journal_of_tasks(run_dir: Path, tasks: dict[str, dict[str, Any]], start: str) -> dict[str, Any]:
    """Write, whole, a journal holding `tasks` (label -> its record, as a folder of format 3 listed them in its
    manifest), for the one-way upgrade of such a folder when it is resumed; returns the manifest's record of it."""
    lines, last, rows = [], start, 0
    for label, entry in tasks.items():
        timing = {k: v for k, v in entry.items() if k not in ("rows", "sha256")}
        body = line_body(label, entry["rows"], entry["sha256"], timing)
        last = link(last, body)
        lines.append(f"{last} {body}\n")
        rows += sum(entry["rows"].values())
    write_atomic(Path(run_dir) / JOURNAL, "".join(lines))
    return {"lines": len(lines), "link": last, "rows": rows}
