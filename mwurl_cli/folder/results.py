"""A results folder made and read back: placed whole under its name, its config and maze copies, the reserve that
lets a full disk still say how the run stopped, and the whole folder loaded as column arrays (`load_run`)."""

from __future__ import annotations

import errno
import os
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mwurl_cli.config.load import CONFIG_YAML
from mwurl_cli.errors import MwurlError
from mwurl_cli.files import sync_folder, write_atomic
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.folder.journal import Finished, finished_tasks
from mwurl_cli.folder.layout import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS, EVAL_COLUMNS_2, EVALS_CSV, SUMMARY_CSV
from mwurl_cli.folder.manifest import FORMAT, read_manifest
from mwurl_cli.params import load_plain


def place_folder(base: Path, name: str, tmp: Path, now: float | None = None) -> Path:
    """Rename the filled folder `tmp` to ``base/<name>-<YYYYmmdd-HHMMSS>``; a suffix -2, -3, ... keeps it from
    replacing another (a rename never replaces a folder that is not empty)."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    for i in range(1, 1000):
        path = base / (f"{name}-{stamp}" if i == 1 else f"{name}-{stamp}-{i}")
        if path.exists():
            continue
        try:
            os.rename(tmp, path)
        except OSError as e:
            if e.errno in (errno.EEXIST, errno.ENOTEMPTY):  # made by another run meanwhile: the next name
                continue
            raise MwurlError(f"{base}: cannot name the results folder {path.name} ({e.strerror or e})") from None
        sync_folder(base)  # the rename survives a power cut
        return path
    raise MwurlError(f"{base}: too many results folders named {name}-{stamp}")  # pragma: no cover


#: A running folder keeps this many bytes of its disk in a file of its own (RESERVE), given back when the disk is
#: full so that the manifest can still say the run stopped (and how far it got).
RESERVE, RESERVE_BYTES = ".reserve", 1 << 20


def make_reserve(run_dir: Path) -> None:
    """Set aside the folder's reserve (see RESERVE_BYTES); best effort, on a disk that has the room."""
    try:
        with open(Path(run_dir) / RESERVE, "wb") as f:
            f.write(bytes(RESERVE_BYTES))
    except OSError:
        (Path(run_dir) / RESERVE).unlink(missing_ok=True)


def release_reserve(run_dir: Path) -> bool:
    """Give the reserve's room back to the disk; whether there was one."""
    try:
        (Path(run_dir) / RESERVE).unlink()
        return True
    except OSError:
        return False


def file_sizes(run_dir: Path, names: list[str]) -> dict[str, int]:
    """The size in bytes of each of the folder's files that exists, by name."""
    sizes = {}
    for name in names:
        try:
            sizes[name] = (Path(run_dir) / name).stat().st_size
        except OSError:
            continue
    return sizes


def write_config(run_dir: Path, data: dict[str, Any]) -> None:
    """Save the resolved config, from which the run can be repeated."""
    write_atomic(run_dir / CONFIG_YAML, yaml.safe_dump(data, sort_keys=False))


def copy_mazes(run_dir: Path, mazes: tuple[Path, ...]) -> None:
    """Keep a copy of every maze in ``run_dir/mazes/``, so the folder can be read (and plotted) on its own."""
    folder = run_dir / "mazes"
    folder.mkdir(exist_ok=True)
    for path in mazes:
        (folder / path.name).write_bytes(path.read_bytes())


class LazyCsvs(Mapping):
    """The method-specific CSVs of a folder by file name, each read (by `read_csv`) when first looked up: a
    comparison reads only what it draws, not the diagnostics of every episode."""

    def __init__(self, paths: dict[str, Path], kinds: Mapping[str, Mapping[str, str]]):
        self._paths, self._kinds, self._data = paths, kinds, {}

    def __getitem__(self, name: str) -> dict[str, np.ndarray]:
        if name not in self._data:
            self._data[name] = read_csv(self._paths[name], kinds=self._kinds.get(name))
        return self._data[name]

    def __contains__(self, name: object) -> bool:
        return name in self._paths

    def __iter__(self) -> Iterator[str]:
        return iter(self._paths)

    def __len__(self) -> int:
        return len(self._paths)


@dataclass
class RunData:
    """One results folder loaded back: its resolved config, manifest, and every CSV as column arrays."""

    path: Path
    config: dict[str, Any]
    manifest: dict[str, Any]
    episodes: dict[str, np.ndarray]
    evals: dict[str, np.ndarray]
    extras: Mapping[str, dict[str, np.ndarray]]
    #: Each finished task's record by label (its journal line: rows, SHA-256, timing).
    tasks: Mapping[str, dict[str, Any]] = field(default_factory=dict, kw_only=True)
    _rows: dict[str, dict[tuple, np.ndarray | slice]] = field(
        default_factory=dict, repr=False, compare=False, kw_only=True
    )

    def maze_text(self, maze: str) -> str | None:
        """The maze grid as run (the copy kept in the folder), or None when the folder has none."""
        path = self.path / "mazes" / f"{maze}.txt"
        return path.read_text(encoding="utf-8") if path.is_file() else None

    def rows_of(self, which: str) -> Mapping[tuple, np.ndarray | slice]:
        """`task_rows(self.episodes or self.evals, (method, maze, seed))`, once per table."""
        if which not in self._rows:
            self._rows[which] = task_rows(getattr(self, which), ("method", "maze", "seed"))
        return self._rows[which]


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


class Blocks(Mapping):
    """Each task's rows as one block, task -> slice(start, stop): the bounds in two arrays, a slice made when asked
    for (100,000 tasks hold two arrays and one dict, not 100,000 slices)."""

    def __init__(self, tasks: list[tuple], starts: np.ndarray, stops: np.ndarray):
        self._at = {task: i for i, task in enumerate(tasks)}
        self._starts, self._stops = starts, stops

    def __getitem__(self, task: tuple) -> slice:
        i = self._at[task]
        return slice(int(self._starts[i]), int(self._stops[i]))

    def __iter__(self) -> Iterator[tuple]:
        return iter(self._at)

    def __len__(self) -> int:
        return len(self._at)


def task_rows(table: dict[str, np.ndarray], keys: tuple[str, ...]) -> Mapping[tuple, np.ndarray | slice]:
    """The rows of each task of a table read back (episodes.csv, evals.csv), in episode order, by the values of its
    `keys` columns (as Python values); tasks in the order they first appear. Rows are a slice where they are one
    block (`column[rows]` is then a view, not a copy), else an array of indices.

    A folder mwurl wrote holds each task's rows in episode order, one after the other (a finished folder after its
    final sort; the audit checks it), so each task is one block: the rows where the episode goes up and the
    number keys (seed, point) stay. A block holding two tasks would end on another one than it starts with (a
    task's rows in it are consecutive), so its text keys (method, maze) are compared at its ends alone: passes
    over number columns, none over text. Tables in any other order (rows of tasks interleaved) are sorted first."""
    n = len(table.get("episode", ()))
    if not n:
        return {}
    episode = table["episode"]
    changed = episode[1:] <= episode[:-1]  # evals.csv's episodes go up by eval_every, episodes.csv's by one
    text = [c for c in keys if table[c].dtype == object]
    for c in keys:
        if c not in text:
            changed |= table[c][1:] != table[c][:-1]
    starts = np.concatenate([[0], np.flatnonzero(changed) + 1])
    ends = np.concatenate([starts[1:], [n]]) - 1
    tasks = [tuple(_plain(v) for v in row) for row in zip(*(table[c][starts] for c in keys), strict=True)]
    same = all((table[c][starts] == table[c][ends]).all() for c in text)
    if same:
        blocks = Blocks(tasks, starts, ends + 1)
        if len(blocks) == len(tasks):
            return blocks
    codes = [np.unique(table[c], return_inverse=True)[1] for c in keys]
    order = np.lexsort([episode, *reversed(codes)])
    cut = np.zeros(n - 1, dtype=bool)
    for c in codes:
        cut |= c[order][1:] != c[order][:-1]
    groups = sorted(np.split(order, np.flatnonzero(cut) + 1), key=lambda g: g.min())
    return {tuple(_plain(table[c][g[0]]) for c in keys): g for g in groups}


def load_run(
    run_dir: Path, kinds: Mapping[str, Mapping[str, str]] | None = None, tasks: Mapping[str, Any] | None = None
) -> RunData:
    """Load a finished or interrupted results folder; anything missing or corrupt raises MwurlError with its place.

    `kinds`: the column kinds of the methods' logs by file name (methods.column_kinds()); `tasks`: the finished
    tasks' records where the caller has read them (an audit), else read here."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise MwurlError(f"{run_dir}: {'not a folder' if run_dir.exists() else 'no such results folder'}")
    manifest = read_manifest(run_dir)
    config_path = run_dir / CONFIG_YAML
    if not config_path.is_file():
        raise MwurlError(f"{run_dir}: not a results folder (no {CONFIG_YAML})")
    try:
        config = load_plain(config_path.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        raise MwurlError(f"{config_path}: corrupt ({str(e).splitlines()[0]})") from None
    if not isinstance(config, dict):
        raise MwurlError(f"{config_path}: corrupt (not a mapping)")
    listed = manifest.get("files") if isinstance(manifest, dict) and isinstance(manifest.get("files"), dict) else None
    names = list(listed) if listed is not None else sorted(p.name for p in run_dir.glob("*.csv"))
    extras = LazyCsvs(
        {
            name: run_dir / name
            for name in names
            if name not in (EPISODES_CSV, EVALS_CSV, SUMMARY_CSV) and (run_dir / name).is_file()
        },
        kinds or {},
    )
    return RunData(
        run_dir,
        config,
        manifest,
        read_csv(run_dir / EPISODES_CSV, EPISODE_COLUMNS),
        _evals(run_dir / EVALS_CSV),
        extras,
        tasks=tasks if tasks is not None else tasks_of(run_dir, manifest),
    )


def tasks_of(run_dir: Path, manifest: Any) -> Mapping[str, Any]:
    """The finished tasks' records: the journal's (folder format 4), or the manifest's list (earlier formats)."""
    if isinstance(manifest, dict) and manifest.get("format") == FORMAT and isinstance(manifest.get("journal"), dict):
        return finished_tasks(run_dir, manifest).tasks
    listed = manifest.get("tasks") if isinstance(manifest, dict) else None
    if not isinstance(listed, dict):
        return {}
    shared: dict[Any, Any] = {}
    return {k: Finished(v, shared) for k, v in listed.items() if isinstance(v, dict)}


def _evals(path: Path) -> dict[str, np.ndarray]:
    """evals.csv; one of an earlier folder (format 2) reads with its behaviour columns unknown (NaN)."""
    data = read_csv(path, EVAL_COLUMNS_2)
    for name in EVAL_COLUMNS[len(EVAL_COLUMNS_2) :]:
        data.setdefault(name, np.full(len(data["value"]), np.nan))
    return data
