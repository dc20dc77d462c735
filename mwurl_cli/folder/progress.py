"""progress.json: what a running folder's writer tells read-only readers (`mwurl status`, `mwurl ls`, a report).

The writer replaces it atomically at most about once a second (`RECORD_SECONDS`), when a stage starts and when
the run ends, and at least every `HEARTBEAT_SECONDS` while the run lives (compiling kernels, a long evaluation),
with the tasks finished, running and left (per stage for a sweep), the episodes and rows written, the time so far and
an estimate of the time left, the last event and any failure, and for a sweep the best point so far on the tuning
seeds. Nothing trusts it: resume and check go by the manifest and the rows. A reader reads at most
`PROGRESS_BYTES` of it and checks the type of every field it shows (`read_progress`); a record that does not read
is reported as such, and one whose writer is gone, or that names another host and has not been updated for
`STALE_SECONDS`, is stale (`freshness`).
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
from pathlib import Path
from typing import Any

from mwurl_cli.files import read_json, write_atomic

PROGRESS = "progress.json"
RECORD_SECONDS = 1.0
#: The writer rewrites the record at least this often while it lives, whatever the run is doing.
HEARTBEAT_SECONDS = 5.0
#: A record of another host not updated for this long is stale: its writer is most likely gone.
STALE_SECONDS = 60.0
#: A record is a few kilobytes; a reader reads no more than this of the file.
PROGRESS_BYTES = 4 << 20
FORMAT = 1
#: The largest pid a record may name (Linux's limit is 2^22).
PID_MAX = 2**31 - 1


def write_progress(run_dir: Path, record: dict[str, Any]) -> None:
    """Replace the folder's progress record (best effort: a record that cannot be written is no reason to stop)."""
    data = {"format": FORMAT, "pid": os.getpid(), "host": socket.gethostname(), "updated": time.time(), **record}
    try:
        write_atomic(Path(run_dir) / PROGRESS, json.dumps(data, indent=1) + "\n")
    except OSError:
        pass


def read_progress(run_dir: Path) -> tuple[dict[str, Any] | None, str | None]:
    """(the record, None), or (None, why there is none to trust: missing, unreadable, too large, of another format
    or shape)."""
    path = Path(run_dir) / PROGRESS
    if not path.is_file():
        return None, "no progress record"
    try:
        record = read_json(path, PROGRESS_BYTES)
    except (OSError, ValueError) as e:
        return None, f"the progress record does not read ({e if isinstance(e, ValueError) else type(e).__name__})"
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        return None, "the progress record is of another format"
    wrong = next((key for key, check in SHAPE.items() if key in record and not check(record[key])), None)
    if wrong is not None:
        return None, f"the progress record's {wrong!r} is not of its type"
    return record, None


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _count(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and 0 <= x < 2**63


def _text(x: Any) -> bool:
    return isinstance(x, str)


def _counts(x: Any, keys: tuple[str, ...]) -> bool:
    return isinstance(x, dict) and all(_count(x.get(k, 0)) for k in keys) and all(_text(k) for k in x)


STAGE_KEYS = ("total", "finished", "running", "left")
BEST_TYPES = {"method": _text, "maze": _text, "values": _text, "metric": _text, "point": _count, "seeds": _count}
#: The type of every field a reader shows (a field may be missing; one of the wrong type spoils the record).
SHAPE = {
    "pid": lambda x: isinstance(x, int) and not isinstance(x, bool),
    "host": _text,
    "updated": _number,
    "status": _text,
    "phase": _text,
    "command": _text,
    "started": _number,
    "elapsed": _number,
    "eta": lambda x: x is None or _number(x),
    "stages": lambda x: isinstance(x, dict) and all(_text(k) and _counts(v, STAGE_KEYS) for k, v in x.items()),
    "episodes": lambda x: _counts(x, ("total", "done")),
    "last": _text,
    "failure": lambda x: x is None or _text(x),
    "best": lambda x: (
        isinstance(x, list)
        and all(
            isinstance(b, dict) and all(check(b.get(k)) for k, check in BEST_TYPES.items()) and _number(b.get("score"))
            for b in x
        )
    ),
}


def writer_alive(record: dict[str, Any]) -> bool | None:
    """Whether the process that writes the record still runs: True or False on this host, None on another (it
    cannot be seen from here). A pid that names no single process (0, -1, a number beyond any pid) is none."""
    if record.get("host") != socket.gethostname():
        return None
    pid = record.get("pid")
    if not isinstance(pid, int) or isinstance(pid, bool) or not 0 < pid <= PID_MAX:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        return "mwurl" in Path(f"/proc/{pid}/cmdline").read_bytes().decode("utf-8", "replace")
    except OSError:
        return True


def freshness(record: dict[str, Any], now: float | None = None) -> tuple[bool, str | None]:
    """(whether the record's writer is most likely still writing it, a note on why not or on what cannot be seen):
    on this host its process is looked at; a record of another host is fresh while it was updated within
    STALE_SECONDS."""
    alive = writer_alive(record)
    if alive is not None:
        return alive, None if alive else "its process is gone and did not mark the folder (a kill or a power cut)"
    age = (time.time() if now is None else now) - float(record.get("updated", 0.0))
    host = record.get("host")
    if age > STALE_SECONDS:
        return False, f"written by {host!r}, which this machine cannot see, and not updated for {age:.0f} s (stale)"
    return True, f"written by {host!r}, which this machine cannot see; last update {max(age, 0):.0f} s ago"
