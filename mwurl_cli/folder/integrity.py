"""A results folder's integrity: one owner at a time, a checked identity, and every row accounted for.

The writer records, per task and file, how many rows it wrote: in a checkpoint for the rows it covers, in the
manifest for a finished task. `inspect_folder` checks a folder against those counts (and the config and mazes
against their hashes) before anything trusts it: resume keeps exactly the counted rows, compare reads only
folders that pass, and `mwurl check DIR` reports the first damage with its file and line.
"""

from __future__ import annotations

import csv
import errno
import fcntl
import hashlib
import json
import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mwurl_cli.config.plan import Plan, Task
from mwurl_cli.errors import MwurlError
from mwurl_cli.files import write_atomic
from mwurl_cli.folder.results import (
    CHECKPOINTS,
    CONFIG_YAML,
    EPISODES_CSV,
    EVALS_CSV,
    MANIFEST,
    key_label,
    key_width,
    manifest_checksum,
    parse_key,
)

LOCK = ".owner.lock"
FORMAT = 3  # 2: manifests that record identity, headers and row counts; 3: evals.csv with the behaviour columns
STATUSES = ("running", "complete", "interrupted", "failed")
CHECKPOINT_MAGIC = b"mwurl checkpoint 2\n"

TaskKey = tuple  # (method, maze, seed), led by the point in a sweep: see config.plan.Task.key


class EarlierFolder(MwurlError):
    """A folder written by an mwurl that did not record row counts: readable, but not accountable."""


# --- one owner ------------------------------------------------------------------------------------------------


class FolderLock:
    """An exclusive, advisory lock on a results folder, held by one mwurl process while it writes there.

    The lock file names its owner (pid, host, command); the lock itself is the kernel's `flock`, so it is released
    on every exit, SIGKILL included, and a file left by a dead owner is recognised as stale and taken over.
    """

    def __init__(self, run_dir: Path, command: str = ""):
        self.path, self.command, self._fd = Path(run_dir) / LOCK, command, None

    def acquire(self) -> FolderLock:
        check_lock_file(self.path.parent)
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise MwurlError(f"{self.path.parent}: cannot take the folder ({e.strerror or e})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as e:
                os.close(fd)
                if e.errno not in (errno.EAGAIN, errno.EACCES):
                    raise MwurlError(f"{self.path.parent}: cannot lock the folder ({e.strerror or e})") from None
                raise MwurlError(
                    f"{self.path.parent}: in use by {describe_owner(self.path)}; wait for it to end, or "
                    "stop it (what it wrote stays resumable)"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:  # else the owner removed the file between our open and our lock: try again on the new one
                break
            os.close(fd)
        owner = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": self.command,
            "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(owner) + "\n").encode(), 0)
        except OSError as e:  # a full disk: the lock cannot name its owner; the file it made goes again
            self.path.unlink(missing_ok=True)
            os.close(fd)
            raise MwurlError(
                f"{self.path.parent}: cannot take the folder ({e.strerror or e}); nothing was changed"
            ) from None
        self._fd = fd
        return self

    def moved_to(self, run_dir: Path) -> None:
        """The folder was renamed while locked (a new run's folder is made under a temporary name)."""
        self.path = Path(run_dir) / LOCK

    def where(self) -> Path | None:
        """The folder the held lock file is in now, wherever the folder was moved (Linux), or None when the lock
        file was removed or this system cannot tell."""
        if self._fd is None:
            return None
        try:
            target = os.readlink(f"/proc/self/fd/{self._fd}")
        except OSError:
            return None
        return None if target.endswith(" (deleted)") else Path(target).parent

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire() if self._fd is None else self

    def __exit__(self, *exc: object) -> None:
        self.release()


def check_lock_file(run_dir: Path) -> None:
    """Refuse a folder whose lock file is something else (a directory, a link): nothing could take it."""
    path = Path(run_dir) / LOCK
    if path.is_symlink() or (path.exists() and not path.is_file()):
        kind = "a link" if path.is_symlink() else "a directory" if path.is_dir() else "not a regular file"
        raise MwurlError(f"{path}: {kind}, not mwurl's lock file; remove it, then run the command again")


def describe_owner(lock_path: Path) -> str:
    """'mwurl (pid 123 on host, since ...: mwurl run ...)' from a lock file, as well as it can be read."""
    try:
        owner = json.loads(lock_path.read_text(encoding="utf-8"))
        return (
            f"another mwurl (pid {owner['pid']} on {owner['host']}, since {owner['since']}: "
            f"{owner.get('command') or 'mwurl'})"
        )
    except (OSError, ValueError, KeyError, TypeError):
        return "another mwurl process"


def owner_of(run_dir: Path) -> str | None:
    """Who holds the folder's lock now, or None when no live process does."""
    path = Path(run_dir) / LOCK
    if not path.is_file():
        return None
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return None
    except OSError:
        return describe_owner(path)
    finally:
        os.close(fd)


# --- identity -------------------------------------------------------------------------------------------------


def sha256_of(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def folder_identity(run_dir: Path, config: dict[str, Any]) -> dict[str, Any]:
    """What a folder's rows were made from: the resolved config (and its file's hash) and every maze copy's hash."""
    mazes = sorted((run_dir / "mazes").glob("*")) if (run_dir / "mazes").is_dir() else []
    return {
        "config": config,
        "config_sha256": sha256_of(run_dir / CONFIG_YAML),
        "mazes": {p.name: sha256_of(p) for p in mazes},
    }


def check_identity(run_dir: Path, identity: dict[str, Any]) -> None:
    """Refuse a folder whose config.yaml or maze copies changed since the run started, saying what changed."""
    path = run_dir / CONFIG_YAML
    if not path.is_file():
        raise MwurlError(f"{path}: missing; the folder cannot be resumed without the config it was run with")
    if sha256_of(path) != identity.get("config_sha256"):
        try:
            now = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError):
            now = None
        where = _first_difference(identity.get("config"), now) if isinstance(now, dict) else None
        what = f"{where} changed" if where else "its text changed"
        raise MwurlError(
            f"{path}: {what} since the run started; its rows were made with the recorded config, so "
            "resuming would mix two settings: restore the file, or start a new run with the new config"
        )
    for name, digest in identity.get("mazes", {}).items():
        maze = run_dir / "mazes" / name
        if not maze.is_file() or sha256_of(maze) != digest:
            state = "is missing" if not maze.is_file() else "changed"
            raise MwurlError(f"{maze}: {state} since the run started; restore it, or start a new run")


def _first_difference(a: Any, b: Any, path: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            sub = f"{path}.{key}" if path else str(key)
            if key not in a or key not in b:
                return f"{sub} ({'added' if key not in a else 'removed'})"
            found = _first_difference(a[key], b[key], sub)
            if found:
                return found
        return None
    return None if a == b else f"{path or 'the config'} ({a!r} -> {b!r})"


# --- checkpoints ----------------------------------------------------------------------------------------------


def checkpoint_path(run_dir: Path, label: str) -> Path:
    """A task's checkpoint file: named by a hash of the task's label, so no two tasks can share one."""
    return Path(run_dir) / CHECKPOINTS / f"{hashlib.sha256(label.encode('utf-8')).hexdigest()[:32]}.ckpt"


def write_checkpoint(
    path: Path, label: str, episodes: int, rows: dict[str, int], digests: dict[str, str], state: bytes
) -> None:
    """Save a task's state after `episodes` episodes, with the rows per file it covers (count and SHA-256),
    atomically."""
    path.parent.mkdir(exist_ok=True)
    header = {
        "task": label,
        "episodes": episodes,
        "rows": rows,
        "sha256": digests,
        "state_sha256": hashlib.sha256(state).hexdigest(),
    }
    write_atomic(path, CHECKPOINT_MAGIC + json.dumps(header).encode() + b"\n" + state)


@dataclass(frozen=True)
class Checkpoint:
    """A task's saved state: episodes done, the rows per file written before it and their SHA-256, the state."""

    episodes: int
    rows: dict[str, int]
    digests: dict[str, str]
    state: bytes


def read_checkpoint(path: Path, label: str, total_episodes: int) -> Checkpoint:
    """Load and verify the checkpoint of task `label`; anything wrong is one located MwurlError."""
    fix = "delete it to rerun that task from its start"
    try:
        data = path.read_bytes()
    except OSError as e:
        raise MwurlError(f"{path}: unreadable checkpoint ({e.strerror or e}); {fix}") from None
    head, sep, state = data[len(CHECKPOINT_MAGIC) :].partition(b"\n")
    try:
        if not data.startswith(CHECKPOINT_MAGIC) or not sep:
            raise ValueError("not a mwurl checkpoint")
        header = json.loads(head)
        episodes, rows, digests = header["episodes"], header["rows"], header["sha256"]
        if not (isinstance(episodes, int) and _is_counts(rows) and _is_digests(digests)):
            raise ValueError("its header has the wrong shape")
    except (ValueError, KeyError, TypeError) as e:
        raise MwurlError(f"{path}: damaged checkpoint ({e}); {fix}") from None
    if header.get("task") != label:
        raise MwurlError(f"{path}: the checkpoint of {header.get('task')!r}, not of {label!r}; {fix}")
    if not 0 <= episodes < total_episodes:
        raise MwurlError(f"{path}: checkpoint at episode {episodes}, outside the run's 0..{total_episodes - 1}; {fix}")
    if hashlib.sha256(state).hexdigest() != header.get("state_sha256"):
        raise MwurlError(f"{path}: damaged checkpoint (its state does not match its checksum); {fix}")
    return Checkpoint(episodes, rows, digests, state)


# --- the manifest ---------------------------------------------------------------------------------------------


def check_manifest(path: Path, manifest: Any) -> dict[str, Any]:
    """The manifest if it has the shape mwurl writes; else one MwurlError saying what is wrong."""

    def bad(why: str) -> MwurlError:
        return MwurlError(f"{path}: damaged manifest ({why}); restore it from a copy, or start a new run")

    if not isinstance(manifest, dict):
        raise bad("not a JSON object")
    if manifest.get("format") != FORMAT:
        raise EarlierFolder(
            f"{path}: written by an earlier mwurl (folder format {manifest.get('format', 1)}, this one writes "
            f"{FORMAT}); this folder can be compared, but not checked or resumed"
        )
    if manifest.get("checksum") != manifest_checksum(manifest):
        raise bad("its checksum does not match its contents: it was edited")
    if manifest.get("status") not in STATUSES:
        raise bad(f"status {manifest.get('status')!r} is not one of {', '.join(STATUSES)}")
    tasks, files, identity = manifest.get("tasks"), manifest.get("files"), manifest.get("identity")
    if not isinstance(tasks, dict) or not all(
        isinstance(t, dict) and _is_counts(t.get("rows")) and _is_digests(t.get("sha256")) for t in tasks.values()
    ):
        raise bad("'tasks' must map each finished task to its timings, row counts and checksums")
    if not isinstance(files, dict) or not all(
        isinstance(c, list) and all(isinstance(x, str) for x in c) for c in files.values()
    ):
        raise bad("'files' must map each CSV file to its columns")
    if not isinstance(identity, dict) or not isinstance(identity.get("mazes"), dict):
        raise bad("'identity' must hold the config and maze hashes")
    return manifest


def _is_digests(digests: Any) -> bool:
    return isinstance(digests, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in digests.items())


def _is_counts(rows: Any) -> bool:
    return isinstance(rows, dict) and all(isinstance(k, str) and isinstance(v, int) and v >= 0 for k, v in rows.items())


# --- rows -----------------------------------------------------------------------------------------------------


@dataclass
class FileRows:
    """One CSV file as scanned: rows per task key, the SHA-256 of each task's first `limit` rows (as the writer
    hashed them: each line with its newline; the hash objects go on with the rows a resume appends), and whether
    its last line was cut short."""

    header: list[str]
    counts: dict[TaskKey, int] = field(default_factory=dict)
    hashes: dict[TaskKey, Any] = field(default_factory=dict)
    partial: bool = False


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
    path: Path, columns: list[str], order: list[TaskKey], limit: dict[TaskKey, int], digests: dict[TaskKey, Any]
) -> FileRows | None:
    """The fast way to the same answer as `scan_file` for a file whose rows are exactly those counted, task after
    task in plan order (a finished run's, after its final sort): each task's block of lines, found from the counts
    alone, hashed as the writer hashed it and matched with the recorded SHA-256; about 1 s for 10 million rows,
    read in pieces of SCAN_BYTES. None at the first thing that does not fit (a row more or fewer, another order, a
    hash): `scan_file` then reads it line by line and names the line."""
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
                if h.hexdigest() != digests.get(key):
                    return None
                out.counts[key], out.hashes[key] = limit[key], h
                at += 1
                h, left = (hashlib.sha256(), tasks[at][1]) if at < len(tasks) else (None, 0)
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


def manifest_path(run_dir: Path) -> Path:
    return Path(run_dir) / MANIFEST


@dataclass
class FolderRows:
    """A results folder checked against its config: finished tasks, where each unfinished one restarts, and per
    file the rows to keep of each unfinished task."""

    finished: set[tuple[str, str, int]]
    starts: dict[Task, Checkpoint | None]
    keep: dict[str, dict[tuple[str, str, int], int]]
    files: dict[str, FileRows]

    def hashes_of(self, task: Task) -> dict[str, Any]:
        """The running SHA-256 of each file's kept rows of an unfinished task, for the writer to go on with."""
        return {name: rows.hashes[task.key] for name, rows in self.files.items() if task.key in rows.hashes}


def inspect_rows(run_dir: Path, plan: Plan, manifest: dict[str, Any]) -> FolderRows:
    """Account for every row of the folder: a finished task's rows must be exactly those the manifest counts, an
    unfinished one's at least those its checkpoint covers (none without one). The first discrepancy raises
    MwurlError naming the file, the line or the task, and what to do."""
    tasks = plan.by_key
    finished, starts, expected, digests = set(), {}, {}, {}
    for key, task in tasks.items():
        done = manifest["tasks"].get(task.label)
        if done is not None:
            finished.add(key)
            expected[key], digests[key] = done["rows"], done["sha256"]
            continue
        path = checkpoint_path(run_dir, task.label)
        starts[task] = read_checkpoint(path, task.label, plan.episodes(task)) if path.is_file() else None
        expected[key], digests[key] = (starts[task].rows, starts[task].digests) if starts[task] else ({}, {})
    files, keep = {}, {}
    for name in {n for rows in expected.values() for n in rows} - set(manifest["files"]):
        raise MwurlError(
            f"{manifest_path(run_dir)}: rows of {name} are counted but the file is not listed; the manifest was edited"
        )
    for name, columns in manifest["files"].items():
        limit = {key: rows.get(name, 0) for key, rows in expected.items()}
        path = run_dir / name
        if not path.is_file():
            lost = sum(limit.values())
            if lost:
                raise MwurlError(f"{path}: missing, but it held {lost} counted rows; restore it, or start a new run")
            continue
        scanned = block_scan(path, columns, list(tasks), limit, {k: d.get(name) for k, d in digests.items()})
        if scanned is None:  # not every row where and as the run wrote it: read line by line, to say where
            due = (lambda key: plan.eval_points(tasks[key])) if name == EVALS_CSV else None
            scanned = scan_file(path, columns, set(tasks), due, limit)
        if scanned.partial and manifest["status"] == "complete":
            raise MwurlError(f"{path}: its last line is cut short in a complete run; the file was damaged")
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
            if want and scanned.hashes[key].hexdigest() != digests[key].get(name):
                raise MwurlError(
                    f"{path}: the rows of {tasks[key].label} differ from those the run wrote (their SHA-256 "
                    "does not match); the file was edited: restore it, or start a new run"
                )
        files[name], keep[name] = scanned, {k: v for k, v in limit.items() if k not in finished}
    return FolderRows(finished, starts, keep, files)
