"""progress.json: what a running folder's writer tells read-only readers (`mwurl status`, `mwurl ls`, a report).

The writer replaces it atomically at most about once a second (`RECORD_SECONDS`), when a stage starts and when
the run ends, with the tasks finished, running and left (per stage for a sweep), the episodes and rows written,
the time so far and an estimate of the time left, the last event and any failure, and for a sweep the best point so
far on the tuning seeds. Nothing trusts it: resume and check go by the manifest and the rows; a record older than
its writer's life, or one that does not read, is reported as such (`read_progress`).
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path
from typing import Any

from mwurl_cli.folder.results import write_atomic

PROGRESS = "progress.json"
RECORD_SECONDS = 1.0
FORMAT = 1


def write_progress(run_dir: Path, record: dict[str, Any]) -> None:
    """Replace the folder's progress record (best effort: a record that cannot be written is no reason to stop)."""
    data = {"format": FORMAT, "pid": os.getpid(), "host": socket.gethostname(), "updated": time.time(), **record}
    try:
        write_atomic(Path(run_dir) / PROGRESS, json.dumps(data, indent=1) + "\n")
    except OSError:
        pass


def read_progress(run_dir: Path) -> tuple[dict[str, Any] | None, str | None]:
    """(the record, None), or (None, why there is none to trust: missing, unreadable, of another format)."""
    path = Path(run_dir) / PROGRESS
    if not path.is_file():
        return None, "no progress record"
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as e:
        return None, f"the progress record does not read ({type(e).__name__})"
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        return None, "the progress record is of another format"
    return record, None


def writer_alive(record: dict[str, Any]) -> bool | None:
    """Whether the process that writes the record still runs: True or False on this host, None on another (it
    cannot be seen from here)."""
    if record.get("host") != socket.gethostname():
        return None
    pid = record.get("pid")
    if not isinstance(pid, int):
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
