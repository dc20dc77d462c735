"""manifest.json: a folder's identity (its config and mazes by hash), its status, its files and the length and
digest of its journal; written whole with a checksum of its contents, and checked for its shape before anything
trusts it."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Any

import yaml

from mwurl_cli.config.load import CONFIG_YAML
from mwurl_cli.errors import MwurlError
from mwurl_cli.files import read_json, write_atomic
from mwurl_cli.folder.layout import MANIFEST
from mwurl_cli.params import load_plain

#: The folder format this mwurl writes. 2: manifests that record identity, headers and row counts; 3: evals.csv
#: with the behaviour columns; 4: finished tasks in tasks.journal (see `journal`), no longer listed in the manifest.
FORMAT = 4
#: The formats this mwurl checks, compares and resumes: a folder of format 3 is upgraded to 4 when it is resumed
#: (its manifest's list of finished tasks becomes its journal); read-only commands leave it as it is.
ACCOUNTABLE = (3, 4)


STATUSES = ("running", "complete", "interrupted", "failed")


class EarlierFolder(MwurlError):
    """A folder written by an mwurl that did not record row counts: readable, but not accountable."""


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
            now = load_plain(path.read_text(encoding="utf-8"))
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


def check_manifest(path: Path, manifest: Any) -> dict[str, Any]:
    """The manifest if it has the shape mwurl writes; else one MwurlError saying what is wrong."""

    def bad(why: str) -> MwurlError:
        return MwurlError(f"{path}: damaged manifest ({why}); restore it from a copy, or start a new run")

    if not isinstance(manifest, dict):
        raise bad("not a JSON object")
    written = manifest.get("format", 1)
    if type(written) is not int or written < 1:
        raise bad(f"format {written!r} is not a folder format")
    if written > FORMAT:
        raise MwurlError(
            f"{path}: written by a later mwurl (folder format {written}, this one reads up to {FORMAT}); "
            "upgrade mwurl to read it"
        )
    if written not in ACCOUNTABLE:
        raise EarlierFolder(
            f"{path}: written by an earlier mwurl (folder format {written}, this one writes "
            f"{FORMAT}); this folder can be compared, but not checked or resumed"
        )
    if manifest.get("checksum") != manifest_checksum(manifest):
        raise bad("its checksum does not match its contents: it was edited")
    if manifest.get("status") not in STATUSES:
        raise bad(f"status {manifest.get('status')!r} is not one of {', '.join(STATUSES)}")
    files, identity = manifest.get("files"), manifest.get("identity")
    if manifest["format"] == 3:
        tasks = manifest.get("tasks")
        if not isinstance(tasks, dict) or not all(
            isinstance(t, dict) and is_counts(t.get("rows")) and is_digests(t.get("sha256")) for t in tasks.values()
        ):
            raise bad("'tasks' must map each finished task to its timings, row counts and checksums")
    elif not _is_journal_record(manifest.get("journal")):
        raise bad("'journal' must hold the journal's number of lines, its last link and its rows")
    if not isinstance(files, dict) or not all(
        isinstance(c, list) and all(isinstance(x, str) for x in c) for c in files.values()
    ):
        raise bad("'files' must map each CSV file to its columns")
    if not isinstance(identity, dict) or not isinstance(identity.get("mazes"), dict):
        raise bad("'identity' must hold the config and maze hashes")
    return manifest


def _is_journal_record(record: Any) -> bool:
    return (
        isinstance(record, dict)
        and all(type(record.get(k)) is int and record[k] >= 0 for k in ("lines", "rows"))
        and isinstance(record.get("link"), str)
    )


def is_digests(digests: Any) -> bool:
    """A mapping of file names to SHA-256 digests in hex, as the writer records them."""
    return isinstance(digests, dict) and all(isinstance(k, str) and is_hex_digest(v) for k, v in digests.items())


_HEX_DIGEST = re.compile(r"[0-9a-f]{64}")


def is_hex_digest(digest: Any) -> bool:
    return isinstance(digest, str) and _HEX_DIGEST.fullmatch(digest) is not None


def is_counts(rows: Any) -> bool:
    return isinstance(rows, dict) and all(isinstance(k, str) and type(v) is int and v >= 0 for k, v in rows.items())


def manifest_path(run_dir: Path) -> Path:
    return Path(run_dir) / MANIFEST


def write_manifest(run_dir: Path, manifest: dict[str, Any]) -> None:
    """Save the manifest (version, command, seeds, status, timings) atomically, with a checksum of its contents (an
    edited timing would otherwise change a summary unnoticed)."""
    data = {k: v for k, v in manifest.items() if k != "checksum"}
    write_atomic(run_dir / MANIFEST, json.dumps({**data, "checksum": manifest_checksum(data)}, indent=2) + "\n")


def manifest_checksum(manifest: dict[str, Any]) -> str:
    """SHA-256 of a manifest's contents but its checksum, in a canonical JSON form."""
    import hashlib

    data = {k: v for k, v in manifest.items() if k != "checksum"}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode("utf-8")).hexdigest()


#: The most of a manifest any reader reads (a manifest that listed 100,000 finished tasks had about 60 MB).
MANIFEST_BYTES = 256 << 20


def read_manifest(run_dir: Path) -> dict[str, Any]:
    """Load a run's manifest; a folder without one is not a results folder, and one that does not read (too large,
    not JSON, nested too deeply) is one MwurlError."""
    path = run_dir / MANIFEST
    if not path.is_file():
        raise MwurlError(f"{run_dir}: not a results folder (no {MANIFEST})")
    try:
        return read_json(path, MANIFEST_BYTES)
    except ValueError as e:
        raise MwurlError(f"{path}: corrupt manifest ({e})") from None
