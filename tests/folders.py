"""Results folders as the tests read and alter them: the finished tasks a folder records, and its journal rewritten
as a run that stopped earlier would have left it (re-chained, the manifest's record with it)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from mwurl_cli.folder.journal import JOURNAL, finished_tasks, first_link, journal_of_tasks
from mwurl_cli.folder.manifest import read_manifest, write_manifest


def finished(folder: Path) -> dict[str, dict[str, Any]]:
    """Each finished task's record (its journal line) by label."""
    return finished_tasks(folder, read_manifest(folder)).tasks


def rewrite_journal(folder: Path, keep: Callable[[str], bool], **manifest_changes: Any) -> None:
    """The journal with only the tasks `keep(label)` accepts, chained anew, and the manifest recording it (with
    `manifest_changes` applied first, such as status="interrupted")."""
    manifest = read_manifest(folder)
    manifest.update(manifest_changes)
    tasks = {label: f.entry() for label, f in finished_tasks(folder, manifest).tasks.items() if keep(label)}
    (folder / JOURNAL).unlink()
    manifest["journal"] = journal_of_tasks(folder, tasks, first_link(manifest["identity"]["config_sha256"]))
    if JOURNAL in manifest.get("sizes", {}):
        manifest["sizes"][JOURNAL] = (folder / JOURNAL).stat().st_size
    write_manifest(folder, manifest)
