"""Every row of a folder accounted for: each CSV scanned against the counts and SHA-256 that the journal and the
checkpoints record, what a resume keeps, and the files put in plan order after a run."""

from __future__ import annotations

import csv
import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli.config.plan import Plan, Task
from mwurl_cli.errors import MwurlError
from mwurl_cli.files import replace_with, write_atomic
from mwurl_cli.folder.checkpoints import CheckpointFile, checkpoint_path, read_checkpoint
from mwurl_cli.folder.journal import Finished
from mwurl_cli.folder.layout import CHECKPOINTS, EPISODES_CSV, EVALS_CSV, key_label, key_width, parse_key
from mwurl_cli.folder.manifest import manifest_path

TaskKey = tuple  # (method, maze, seed), led by the point in a sweep: see config.plan.Task.key


@dataclass
class FileRows:
    """One CSV file as scanned: rows per task key, the SHA-256 of each task's first `limit` rows (as the writer
    hashed them: each line with its newline; the hash objects go on with the rows a resume appends), and whether
    its last line was cut short."""

    header: list[str]
    counts: dict[TaskKey, int] = field(default_factory=dict)
    hashes: dict[TaskKey, Any] = field(default_factory=dict)
    partial: bool = False
    verified: bool = False  # every task's counted rows already matched their recorded SHA-256 (`block_scan`)


def scan_file(
    path: Path,
    columns: list[str],
    keys: set[TaskKey],
    points: Callable[[TaskKey], list[int]] | None,
    limit: dict[TaskKey, int],
) -> FileRows:
    """Count a CSV file's rows per task, checking its header, that every row belongs to a planned task, and for
    episodes.csv and evals.csv that the first `limit[key]` rows of a task hold the expected episodes in order
    (`points(key)`: a task's evaluation points; None: 0, 1, 2, ...). Raises MwurlError at the first bad line."""
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise MwurlError(f"{path}: not UTF-8 (byte {e.start}); the file was damaged or edited") from None
    lines = text.split("\n")
    partial = lines[-1] != ""
    lines = lines[:-1]  # a last line without its newline was cut short by a kill
    if not lines:
        if partial:
            raise MwurlError(f"{path}:1: the header line is cut short; the file was damaged")
        raise MwurlError(f"{path}: empty (no header line); the file was damaged")
    header = lines[0].split(",")
    if header != columns:
        raise MwurlError(f"{path}:1: header {lines[0]!r} is not the {','.join(columns)!r} the run wrote")
    out = FileRows(header, partial=partial)
    n_commas = len(columns) - 1
    k = key_width(columns)
    check_episode = path.name in (EPISODES_CSV, EVALS_CSV)
    known: dict[tuple[str, ...], TaskKey] = {}  # the key of each task, parsed and checked once
    kept: dict[TaskKey, list[str]] = {}  # the first limit[key] lines of each task, hashed at the end
    for number, line in enumerate(lines[1:], start=2):
        fields, n = _fields(line, k)
        if n != n_commas:
            raise MwurlError(
                f"{path}:{number}: {n + 1} fields where the header has {n_commas + 1}; the file was damaged or edited"
            )
        key = known.get(tuple(fields[:k]))
        if key is None:
            key = known[tuple(fields[:k])] = _task_key(path, number, fields, keys, k)
            kept[key] = []
        i = out.counts.get(key, 0)
        out.counts[key] = i + 1
        if i < limit.get(key, 0):
            kept[key].append(line)
            if check_episode:
                due = None if points is None else points(key)
                expected = i if due is None else (due[i] if i < len(due) else None)
                if fields[k] != str(expected):
                    what = "episode" if due is None else "evaluation point"
                    raise MwurlError(
                        f"{path}:{number}: {key_label(key)}: {what} {fields[k]} where "
                        f"{expected} was due (a duplicated, missing or reordered row)"
                    )
    for key, rows in kept.items():
        if rows:
            out.hashes[key] = hashlib.sha256(("\n".join(rows) + "\n").encode("utf-8"))
    return out


#: block_scan reads a file in pieces of this many bytes (its memory is about twice this, whatever the file's size).
SCAN_BYTES = 1 << 24


def block_scan(
    path: Path,
    columns: list[str],
    order: list[TaskKey],
    limit: dict[TaskKey, int],
    digest: Callable[[TaskKey], str | None],
    keep: set[TaskKey] = frozenset(),
) -> FileRows | None:
    """The fast way to the same answer as `scan_file` for a file whose rows are exactly those counted, task after
    task in plan order (a finished run's, after its final sort): each task's block of lines, found from the counts
    alone, hashed as the writer hashed it and matched with the recorded SHA-256 (`digest(key)`); about 1 s for 10
    million rows, read in pieces of SCAN_BYTES. The running hashes are kept for the tasks in `keep` alone (the
    unfinished ones a resume goes on hashing). None at the first thing that does not fit (a row more or fewer,
    another order, a hash): `scan_file` then reads it line by line and names the line."""
    header = (",".join(columns) + "\n").encode("utf-8")
    tasks = [(key, limit[key]) for key in order if limit.get(key, 0)]
    out, at = FileRows(list(columns)), 0  # at: the task whose rows come next
    with open(path, "rb") as f:
        if f.read(len(header)) != header:
            return None
        h, left = (hashlib.sha256(), tasks[0][1]) if tasks else (None, 0)
        while piece := f.read(SCAN_BYTES):
            view, start = memoryview(piece), 0
            newlines = np.flatnonzero(np.frombuffer(piece, dtype=np.uint8) == 10)
            used = 0  # newlines of this piece taken by the tasks before
            while start < len(piece):
                if h is None:  # rows beyond the counted ones
                    return None
                if left > len(newlines) - used:  # the task goes on in the next piece
                    h.update(view[start:])
                    left -= len(newlines) - used
                    break
                end = int(newlines[used + left - 1]) + 1
                h.update(view[start:end])
                used, start = used + left, end
                key = tasks[at][0]
                if h.hexdigest() != digest(key):
                    return None
                out.counts[key] = limit[key]
                if key in keep:
                    out.hashes[key] = h
                at += 1
                h, left = (hashlib.sha256(), tasks[at][1]) if at < len(tasks) else (None, 0)
    out.verified = True
    return out if h is None else None


def _fields(line: str, k: int) -> tuple[list[str], int]:
    """A line's fields (the first k + 1 of them and the rest, where nothing is quoted) and its count of commas."""
    if '"' in line:
        fields = next(csv.reader([line]))
        return fields, len(fields) - 1
    return line.split(",", k + 1), line.count(",")


def _task_key(path: Path, number: int, fields: list[str], keys: set[TaskKey], k: int) -> TaskKey:
    try:
        key = parse_key(fields, k)
    except ValueError:
        shown = f"seed {fields[k - 1]!r}" if k == 3 else f"point {fields[0]!r} or seed {fields[3]!r}"
        raise MwurlError(f"{path}:{number}: {shown} is not an integer") from None
    if key not in keys:
        raise MwurlError(f"{path}:{number}: a row of {key_label(key)}, which the run's config does not plan")
    return key


def keep_rows(path: Path, keep: dict[TaskKey, int], finished: set[TaskKey]) -> None:
    """Rewrite a CSV file with the first keep[key] rows of each unfinished task and every row of a finished one
    (a last line cut short is dropped); nothing is written when that is the file as it is."""
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    body, tail = lines[1:-1], lines[-1]
    seen: dict[TaskKey, int] = {}
    kept = [lines[0]]
    k = key_width(lines[0])
    for line in body:
        fields = next(csv.reader([line])) if '"' in line else line.split(",", k)
        key = parse_key(fields, k)
        seen[key] = seen.get(key, 0) + 1
        if key in finished or seen[key] <= keep.get(key, 0):
            kept.append(line)
    if len(kept) == len(lines) - 1 and tail == "":
        return
    write_atomic(path, "\n".join(kept) + "\n")


def leftovers(run_dir: Path) -> list[Path]:
    """Temporary files that an interrupted atomic write left behind."""
    return [
        p
        for folder in (run_dir, run_dir / CHECKPOINTS)
        if folder.is_dir()
        for p in folder.iterdir()
        if p.name.startswith(".") and ".tmp" in p.name
    ]


@dataclass
class FolderRows:
    """A results folder checked against its config: finished tasks, where each unfinished one restarts, and per
    file the rows to keep of each unfinished task."""

    finished: set[tuple[str, str, int]]
    starts: dict[Task, CheckpointFile | None]
    keep: dict[str, dict[tuple[str, str, int], int]]
    files: dict[str, FileRows]

    def hashes_of(self, task: Task) -> dict[str, Any]:
        """The running SHA-256 of each file's kept rows of an unfinished task, for the writer to go on with."""
        return {name: rows.hashes[task.key] for name, rows in self.files.items() if task.key in rows.hashes}


def inspect_rows(run_dir: Path, plan: Plan, manifest: dict[str, Any], done: dict[str, Finished]) -> FolderRows:
    """Account for every row of the folder: a finished task's rows must be exactly those its record (`done`, the
    journal's by label) counts, an unfinished one's at least those its checkpoint covers (none without one). The
    first discrepancy raises MwurlError naming the file, the line or the task, and what to do."""
    tasks = plan.by_key
    finished, starts, expected = set(), {}, {}
    for key, task in tasks.items():
        record = done.get(task.label)
        if record is not None:
            finished.add(key)
            expected[key] = record.rows
            continue
        path = checkpoint_path(run_dir, task.label)
        starts[task] = read_checkpoint(path, task.label, plan.episodes(task)) if path.is_file() else None
        expected[key] = starts[task].rows if starts[task] else {}
    resumed = {t.key: c for t, c in starts.items() if c is not None}

    def digest(key: TaskKey, name: str) -> str | None:
        return done[tasks[key].label].digest(name) if key in finished else resumed[key].digests.get(name)

    for name in {n for rows in expected.values() for n in rows} - set(manifest["files"]):
        raise MwurlError(
            f"{manifest_path(run_dir)}: rows of {name} are counted but the file is not listed; the manifest was edited"
        )
    files, keep = {}, {}
    for name, columns in manifest["files"].items():
        limit = {key: rows.get(name, 0) for key, rows in expected.items()}
        scanned = _scanned(run_dir / name, columns, plan, limit, lambda key, name=name: digest(key, name), resumed)
        if scanned is None:
            continue
        if scanned.partial and manifest["status"] == "complete":
            raise MwurlError(f"{run_dir / name}: its last line is cut short in a complete run; the file was damaged")
        _accounted(run_dir, name, scanned, limit, finished, tasks, lambda key, name=name: digest(key, name))
        files[name], keep[name] = scanned, {k: v for k, v in limit.items() if k not in finished}
    return FolderRows(finished, starts, keep, files)


def _scanned(
    path: Path, columns: list[str], plan: Plan, limit: dict, digest: Callable, resumed: dict
) -> FileRows | None:
    """The file scanned (the fast way where it holds exactly the counted rows in plan order); None where it is
    missing and held no counted row."""
    if not path.is_file():
        lost = sum(limit.values())
        if lost:
            raise MwurlError(f"{path}: missing, but it held {lost} counted rows; restore it, or start a new run")
        return None
    tasks = plan.by_key
    scanned = block_scan(path, columns, list(tasks), limit, digest, set(resumed))
    if scanned is None:  # not every row where and as the run wrote it: read line by line, to say where
        due = (lambda key: plan.eval_points(tasks[key])) if path.name == EVALS_CSV else None
        scanned = scan_file(path, columns, set(tasks), due, limit)
    return scanned


def _accounted(
    run_dir: Path, name: str, scanned: FileRows, limit: dict, finished: set, tasks: dict, digest: Callable
) -> None:
    """Every task's rows of one file against its count and SHA-256: the first that differs is one MwurlError."""
    path = run_dir / name
    for key, want in limit.items():
        have = scanned.counts.get(key, 0)
        if have < want or (key in finished and have != want):
            label = tasks[key].label
            what = "the finished task wrote" if key in finished else "its checkpoint covers"
            fix = (
                "restore the file, or start a new run"
                if key in finished
                else f"restore the file, or delete {checkpoint_path(run_dir, label)} to rerun that task"
            )
            raise MwurlError(
                f"{path}: {label} has {have} rows where {what} {want} (rows were lost or duplicated); {fix}"
            )
        if want and not scanned.verified and scanned.hashes[key].hexdigest() != digest(key):
            raise MwurlError(
                f"{path}: the rows of {tasks[key].label} differ from those the run wrote (their SHA-256 "
                "does not match); the file was edited: restore it, or start a new run"
            )


def sort_rows(run_dir: Path, plan: Any, names: list[str], blocks: dict[str, Any] | None = None) -> None:
    """After a run: put the rows of each named CSV in plan order (`plan.rank`; a task's rows as produced), so a run
    gives byte-identical files however its tasks were scheduled, interrupted or resumed. Each file is rewritten as
    its header and then each task's byte ranges in plan order: `blocks` (file -> flat (rank, offset, length) per
    append) where the writer made and located every append (a fresh run), else found by `task_blocks`. A file
    already in plan order is left as it is."""
    for name in names:
        path = run_dir / name
        if not path.is_file():
            continue
        flat = blocks.get(name, ()) if blocks is not None else task_blocks(path, plan)
        found = np.asarray(flat, dtype=np.int64).reshape(-1, 3)
        if not len(found) or (np.diff(found[:, 0]) >= 0).all():
            continue
        ordered = np.argsort(found[:, 0], kind="stable")
        copy_ranges(path, found[ordered, 1:].tolist())


def task_blocks(path: Path, plan: Any) -> list[int]:
    """(rank of the task, byte offset, length) of each run of consecutive rows of one task in a CSV file, flat; a
    task's key is read only where a line's prefix changes (rows come in blocks of one task each)."""
    out: list[int] = []
    with open(path, "rb") as f:
        header = f.readline()
        k = key_width(header.decode("utf-8"))
        offset, prefix = len(header), b"\0"
        for line in f:
            if not line.startswith(prefix):
                text = line.decode("utf-8")
                if '"' in text:  # a quoted field: let the csv module split it
                    fields, prefix = next(csv.reader([text])), b"\0"
                else:
                    fields = text.split(",", k)
                    prefix = (",".join(fields[:k]) + ",").encode("utf-8")
                out += (plan.rank[plan.by_key[parse_key(fields, k)]], offset, 0)
            out[-1] += len(line)
            offset += len(line)
    return out


def copy_ranges(path: Path, ranges: list[tuple[int, int]]) -> None:
    """Rewrite a CSV file as its header and then the byte ranges (offset, length), in that order, never holding the
    file in memory; atomic, like `write_atomic`."""

    def write(tmp: Path) -> None:
        with open(path, "rb") as src, open(tmp, "wb") as out:
            out.write(src.readline())
            for offset, length in ranges:
                out.write(os.pread(src.fileno(), length, offset))

    replace_with(path, write)
