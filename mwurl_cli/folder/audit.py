"""A results folder opened as `mwurl resume`, `check`, `compare` and `export` open it: one set of checks, so that
what `check` says of a folder is what `resume` will do with it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mwurl_cli.config.load import Config
from mwurl_cli.config.plan import Plan, check_config, load_run_config, make_plan
from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.folder.journal import JOURNAL, Journal, finished_tasks
from mwurl_cli.folder.layout import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS, EVALS_CSV
from mwurl_cli.folder.lock import check_lock_file, owner_of
from mwurl_cli.folder.manifest import check_identity, check_manifest, manifest_path, read_manifest
from mwurl_cli.folder.rows import inspect_rows, leftovers
from mwurl_cli.methods import column_kinds
from mwurl_cli.model.gym_import import check_environments, environments_of


@dataclass
class Opened:
    """A folder whose owner, manifest, config and mazes passed their checks: its manifest, config and plan."""

    run_dir: Path
    manifest: dict[str, Any]
    config: Config
    plan: Plan
    journal: Journal  # the finished tasks, verified line by line


def open_folder(run_dir: Path, runnable: bool = True, locked_here: bool = False) -> Opened:
    """Check a folder's lock, owner, manifest, config and mazes against their hashes and (with `runnable`, for an
    unfinished run) that its config still runs on the models it started on; the first problem raises MwurlError.
    `locked_here`: this process holds the folder's lock."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise MwurlError(f"{run_dir}: {'not a folder' if run_dir.exists() else 'no such results folder'}")
    check_lock_file(run_dir)
    owner = None if locked_here else owner_of(run_dir)
    if owner:
        raise MwurlError(
            f"{run_dir}: in use by {owner}; wait for it to end, or stop it (what it wrote stays resumable)"
        )
    manifest = check_manifest(manifest_path(run_dir), read_manifest(run_dir))
    check_identity(run_dir, manifest["identity"])
    config = load_run_config(run_dir, manifest.get("selection"))
    if runnable and manifest["status"] != "complete":
        check_environments(run_dir, manifest.get("environments", {}), environments_of(check_config(config)))
    plan = make_plan(config)
    journal = finished_tasks(run_dir, manifest, {t.label for t in plan.tasks})
    return Opened(run_dir, manifest, config, plan, journal)


@dataclass
class Audit:
    """What a sound folder holds: its status, its tasks, and for an unfinished run where each task restarts."""

    run_dir: Path
    status: str
    tasks: int
    finished: int
    restarts: dict[str, int] = field(default_factory=dict)  # unfinished task -> episodes it would resume from
    notes: list[str] = field(default_factory=list)
    records: dict[str, dict[str, Any]] = field(default_factory=dict)  # finished task -> its record (the journal's)

    @property
    def complete(self) -> bool:
        return self.status == "complete"


def audit_folder(run_dir: Path, values: bool = True, runnable: bool = True, locked_here: bool = False) -> Audit:
    """`open_folder`, then every row against the counts and checksums recorded, checkpoints, and (with `values`, for
    a complete run) every value of every CSV; the first damage raises MwurlError with its file and line."""
    opened = open_folder(run_dir, runnable, locked_here)
    manifest, plan = opened.manifest, opened.plan
    if values and manifest["status"] == "complete":
        # Values first: a number that is not finite, or a column twice, is named with its line; a row edited in any
        # other way is found by the row checksums below.
        kinds = column_kinds()
        for name in manifest["files"]:
            if (opened.run_dir / name).is_file():
                columns = {EPISODES_CSV: EPISODE_COLUMNS, EVALS_CSV: EVAL_COLUMNS}.get(name)
                read_csv(opened.run_dir / name, columns, kinds.get(name))
    rows = inspect_rows(opened.run_dir, plan, manifest, opened.journal.tasks)
    finished = len(opened.journal.tasks)
    if manifest["status"] == "complete" and finished < len(plan.tasks):
        raise MwurlError(
            f"{manifest_path(opened.run_dir)}: status complete, but {len(plan.tasks) - finished} of "
            f"{len(plan.tasks)} tasks are not recorded as finished; the manifest or the journal was edited"
        )
    notes = [f"{p}: left by an interrupted write; resume removes it" for p in leftovers(opened.run_dir)]
    restarts = {t.label: (c.episodes if c else 0) for t, c in rows.starts.items()}
    if opened.journal.cut:
        notes.append(f"{opened.run_dir / JOURNAL}: its last line was cut short by a kill; resume drops it")
    return Audit(opened.run_dir, manifest["status"], len(plan.tasks), finished, restarts, notes, opened.journal.tasks)
