"""`mwurl check DIR`: a results folder checked as resume and compare would check it, without changing it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.integrity import check_identity, check_manifest, inspect_rows, leftovers, manifest_path, owner_of
from mwurl_cli.folder.results import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS, EVALS_CSV, read_csv, read_manifest
from mwurl_cli.methods import column_kinds
from mwurl_cli.run.plan import check_config, load_run_config, plan_tasks


@dataclass
class Audit:
    """What a sound folder holds: its status, its tasks, and for an unfinished run where each task restarts."""

    run_dir: Path
    status: str
    tasks: int
    finished: int
    restarts: dict[str, int] = field(default_factory=dict)  # unfinished task -> episodes it would resume from
    notes: list[str] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.status == "complete"


def audit_folder(run_dir: Path, values: bool = True, runnable: bool = True, locked_here: bool = False) -> Audit:
    """Check a folder's owner, manifest, config and mazes against their hashes, every row against the counts and
    checksums recorded, checkpoints, (with `values`, for a complete run) every value of every CSV, and (with
    `runnable`, for an unfinished run) that its config can still run; the first damage raises MwurlError with its
    file and line. `locked_here`: this process holds the folder's lock (compare writing into it)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise MwurlError(f"{run_dir}: {'not a folder' if run_dir.exists() else 'no such results folder'}")
    owner = None if locked_here else owner_of(run_dir)
    if owner:
        raise MwurlError(f"{run_dir}: in use by {owner}; check it when that command has ended")
    manifest = check_manifest(manifest_path(run_dir), read_manifest(run_dir))
    check_identity(run_dir, manifest["identity"])
    config = load_run_config(run_dir, manifest.get("selection"))
    if runnable and manifest["status"] != "complete":
        check_config(config)
    if values and manifest["status"] == "complete":
        # Values first: a number that is not finite, or a column twice, is named with its line; a row edited in any
        # other way is found by the row checksums below.
        kinds = column_kinds()
        for name in manifest["files"]:
            if (run_dir / name).is_file():
                columns = {EPISODES_CSV: EPISODE_COLUMNS, EVALS_CSV: EVAL_COLUMNS}.get(name)
                read_csv(run_dir / name, columns, kinds.get(name))
    rows = inspect_rows(run_dir, config, manifest)
    plan = plan_tasks(config)
    finished = sum(t.label in manifest["tasks"] for t in plan)
    if manifest["status"] == "complete" and finished < len(plan):
        raise MwurlError(
            f"{manifest_path(run_dir)}: status complete, but {len(plan) - finished} of {len(plan)} "
            "tasks are not recorded as finished; the manifest was edited"
        )
    notes = [f"{p}: left by an interrupted write; resume removes it" for p in leftovers(run_dir)]
    restarts = {t.label: (c.episodes if c else 0) for t, c in rows.starts.items()}
    return Audit(run_dir, manifest["status"], len(plan), finished, restarts, notes)
