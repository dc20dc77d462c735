"""The results folder: layout, append-and-flush CSV logs, the manifest, atomic writes, and loading back."""

from __future__ import annotations

import csv
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mwurl_cli.errors import MwurlError

EPISODES_CSV, EVALS_CSV, MANIFEST, CONFIG_YAML, SUMMARY_CSV = (
    "episodes.csv", "evals.csv", "manifest.json", "config.yaml", "summary.csv")
KEY_COLUMNS = ("method", "maze", "seed", "episode")
EPISODE_COLUMNS = (*KEY_COLUMNS, "return", "discounted_return", "steps", "goal")
EVAL_COLUMNS = (*KEY_COLUMNS, "value", "success", "optimal", "gap")
INTEGER_COLUMNS = ("seed", "episode", "steps", "goal")


def create_run_dir(base: Path, name: str, now: float | None = None) -> Path:
    """A new folder ``base/<name>-<YYYYmmdd-HHMMSS>``; a suffix -2, -3, ... keeps it from replacing another."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    try:
        base.mkdir(parents=True, exist_ok=True)
        for i in range(1, 1000):
            path = base / (f"{name}-{stamp}" if i == 1 else f"{name}-{stamp}-{i}")
            try:
                path.mkdir()
                return path
            except FileExistsError:
                continue
    except OSError as e:
        raise MwurlError(f"{base}: cannot create the results folder ({e.strerror or e})") from None
    raise MwurlError(f"{base}: too many results folders named {name}-{stamp}")  # pragma: no cover


def write_atomic(path: Path, text: str) -> None:
    """Write text to a temporary file beside `path`, then rename it over `path`: readers see old or new, never half."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_config(run_dir: Path, data: dict[str, Any]) -> None:
    """Save the resolved config, from which the run can be repeated."""
    write_atomic(run_dir / CONFIG_YAML, yaml.safe_dump(data, sort_keys=False))


def write_manifest(run_dir: Path, manifest: dict[str, Any]) -> None:
    """Save the manifest (version, command, seeds, status, timings) atomically."""
    write_atomic(run_dir / MANIFEST, json.dumps(manifest, indent=2) + "\n")


def read_manifest(run_dir: Path) -> dict[str, Any]:
    """Load a run's manifest; a folder without one is not a results folder."""
    path = run_dir / MANIFEST
    if not path.is_file():
        raise MwurlError(f"{run_dir}: not a results folder (no {MANIFEST})")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise MwurlError(f"{path}: corrupt manifest ({e})") from None


class CsvLog:
    """A long-format CSV file with one header; rows are appended and flushed as they are produced."""

    def __init__(self, path: Path, columns: tuple[str, ...]):
        self.path, self.columns = path, columns
        new = not path.exists() or path.stat().st_size == 0
        self._file = open(path, "a", encoding="utf-8", newline="")
        self._writer = csv.writer(self._file, lineterminator="\n")
        if new:
            self._writer.writerow(columns)
            self._file.flush()

    def append(self, rows: list[tuple]) -> None:
        self._writer.writerows(rows)
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def read_csv(path: Path, columns: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Load a results CSV into one array per column; a missing, truncated or edited file raises MwurlError."""
    if not path.is_file():
        raise MwurlError(f"{path}: missing; the results folder is incomplete")
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None or tuple(header[: len(columns)]) != columns:
            raise MwurlError(f"{path}:1: unexpected header {header}; expected {','.join(columns)}")
        rows = []
        for row in reader:
            if len(row) != len(header):
                raise MwurlError(f"{path}:{reader.line_num}: {len(row)} fields where the header has {len(header)}; "
                                 "the file is truncated or was edited")
            rows.append(row)
    data: dict[str, np.ndarray] = {}
    for i, name in enumerate(columns):
        column = [r[i] for r in rows]
        if name in ("method", "maze"):
            data[name] = np.array(column, dtype=object)
            continue
        convert = int if name in INTEGER_COLUMNS else float
        try:
            data[name] = np.array([convert(v) for v in column], dtype=np.int64 if convert is int else float)
        except ValueError:
            bad = next(j for j, v in enumerate(column) if not _converts(convert, v))
            raise MwurlError(f"{path}:{bad + 2}: column {name!r} holds {column[bad]!r}, not {'an integer' if convert is int else 'a number'}") from None
    return data


def _converts(convert: type, text: str) -> bool:
    try:
        convert(text)
    except ValueError:
        return False
    return True


def write_summary(run_dir: Path, rows: list[dict[str, Any]]) -> Path:
    """Write summary.csv (one row per maze and method) atomically; returns its path."""
    import io

    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    path = run_dir / SUMMARY_CSV
    write_atomic(path, buf.getvalue())
    return path
