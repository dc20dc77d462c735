"""Checkpoint files: an unfinished task's saved state, the episodes it covers and the rows per file written before
it (count and SHA-256), each file written whole and checked when read back."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from mwurl_cli.errors import MwurlError
from mwurl_cli.files import write_atomic
from mwurl_cli.folder.layout import CHECKPOINTS
from mwurl_cli.folder.manifest import is_counts, is_digests

CHECKPOINT_MAGIC = b"mwurl checkpoint 2\n"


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
class CheckpointFile:
    """A task's saved state: episodes done, the rows per file written before it and their SHA-256, the state."""

    episodes: int
    rows: dict[str, int]
    digests: dict[str, str]
    state: bytes


def read_checkpoint(path: Path, label: str, total_episodes: int) -> CheckpointFile:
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
        if not (isinstance(episodes, int) and is_counts(rows) and is_digests(digests)):
            raise ValueError("its header has the wrong shape")
    except (ValueError, KeyError, TypeError) as e:
        raise MwurlError(f"{path}: damaged checkpoint ({e}); {fix}") from None
    if header.get("task") != label:
        raise MwurlError(f"{path}: the checkpoint of {header.get('task')!r}, not of {label!r}; {fix}")
    if not 0 <= episodes < total_episodes:
        raise MwurlError(f"{path}: checkpoint at episode {episodes}, outside the run's 0..{total_episodes - 1}; {fix}")
    if hashlib.sha256(state).hexdigest() != header.get("state_sha256"):
        raise MwurlError(f"{path}: damaged checkpoint (its state does not match its checksum); {fix}")
    return CheckpointFile(episodes, rows, digests, state)
