"""The results folder: layout, append-and-flush CSV logs, the manifest, atomic writes, and loading back."""

from __future__ import annotations

import csv
import io
import json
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
from mwurl_cli.files import read_json, replace_with, write_atomic

EPISODES_CSV, EVALS_CSV, MANIFEST, SUMMARY_CSV = "episodes.csv", "evals.csv", "manifest.json", "summary.csv"
KEY_COLUMNS = ("method", "maze", "seed", "episode")
EPISODE_COLUMNS = (*KEY_COLUMNS, "return", "discounted_return", "steps", "goal")
#: value, success, gap: of the deployed policy; behaviour_*: of what the method does while it learns (the
#: standard error is empty when the value is exact).
EVAL_COLUMNS = (
    *KEY_COLUMNS,
    "value",
    "success",
    "optimal",
    "gap",
    "stationary",
    "behaviour_value",
    "behaviour_success",
    "behaviour_se",
)
#: The columns every evals.csv of folder format 2 (before the behaviour columns) already had.
EVAL_COLUMNS_2 = EVAL_COLUMNS[:9]
POLICY_COLUMNS = ("state", "row", "col", "value", "up", "right", "down", "left")
#: The final policy of a model that is no grid of four moves (Taxi, say): one row per state.
POLICY_TABLE_CSV = "policy-table.csv"
POLICY_TABLE_COLUMNS = ("state", "label", "value", "action", "probability")
#: The kinds of the columns every results folder has ("int", "float", "text", or "optional": a number that may be
#: empty); a method declares those of its own logs (MethodSpec.logs), and any other column is a float.
KINDS = {
    "point": "int",
    "method": "text",
    "maze": "text",
    "seed": "int",
    "episode": "int",
    "steps": "int",
    "goal": "int",
    "state": "int",
    "row": "int",
    "col": "int",
    "label": "text",
    "action": "text",
    "behaviour_se": "optional",
}
CHECKPOINTS = "checkpoints"
#: A sweep's points, one row each (see `sweep`).
POINTS_CSV = "points.csv"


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
            return path
        except OSError:
            continue
    raise MwurlError(f"{base}: too many results folders named {name}-{stamp}")  # pragma: no cover


def _rows_of(reader: Any, header: list[str], path: Path) -> list[list[str]]:
    """The rows after the header; one with the wrong number of fields raises MwurlError naming its line."""
    rows = []
    for row in reader:
        if len(row) != len(header):
            raise MwurlError(
                f"{path}:{reader.line_num}: {len(row)} fields where the header has {len(header)}; "
                "the file is truncated or was edited"
            )
        rows.append(row)
    return rows


def key_width(header: str | list[str]) -> int:
    """How many leading columns name a row's task: 4 in a sweep's files (point, method, maze, seed), else 3."""
    first = header[0] if isinstance(header, list) else header.partition(",")[0]
    return 4 if first == "point" else 3


def parse_key(fields: list[str], k: int) -> tuple:
    """A row's task key (as `plan.task_key` makes it) from its first k fields; ValueError if a number is not one."""
    if k == 4:
        return (int(fields[0]), fields[1], fields[2], int(fields[3]))
    return (fields[0], fields[1], int(fields[2]))


def key_label(key: tuple) -> str:
    """A task key as the messages name it (as `plan.Task.label`)."""
    where = f"{key[-3]}/{key[-2]}/seed {key[-1]}"
    return where if len(key) == 3 else f"point {key[0]}/{where}"


def sort_rows(run_dir: Path, plan: Any, names: list[str], blocks: dict[str, list] | None = None) -> None:
    """After a run: put the rows of each named CSV in plan order (`plan.rank`; a task's rows as produced), so a run
    gives byte-identical files however its tasks were scheduled, interrupted or resumed. Each file is rewritten as
    its header and then each task's byte ranges in plan order: `blocks` (file -> (task, offset, length) per append)
    where the writer made and located every append (a fresh run), else found by `task_blocks`. A file already in
    plan order is left as it is."""
    for name in names:
        path = run_dir / name
        if not path.is_file():
            continue
        found = blocks.get(name, []) if blocks is not None else task_blocks(path, plan)
        ranks = [plan.rank[task] for task, _, _ in found]
        if all(a <= b for a, b in zip(ranks, ranks[1:], strict=False)):
            continue
        ordered = sorted(range(len(found)), key=lambda i: (ranks[i], i))
        copy_ranges(path, [found[i][1:] for i in ordered])


def task_blocks(path: Path, plan: Any) -> list[tuple[Any, int, int]]:
    """(task, byte offset, length) of each run of consecutive rows of one task in a CSV file; a task's key is read
    only where a line's prefix changes (rows come in blocks of one task each)."""
    out: list[tuple[Any, int, int]] = []
    with open(path, "rb") as f:
        header = f.readline()
        k = key_width(header.decode("utf-8"))
        offset, prefix, task = len(header), b"\0", None
        for line in f:
            if not line.startswith(prefix):
                text = line.decode("utf-8")
                if '"' in text:  # a quoted field: let the csv module split it
                    fields, prefix = next(csv.reader([text])), b"\0"
                else:
                    fields = text.split(",", k)
                    prefix = (",".join(fields[:k]) + ",").encode("utf-8")
                task = plan.by_key[parse_key(fields, k)]
                out.append((task, offset, 0))
            last = out[-1]
            out[-1] = (last[0], last[1], last[2] + len(line))
            offset += len(line)
    return out


def copy_ranges(path: Path, ranges: list[tuple[int, int]]) -> None:
    """Rewrite a CSV file as its header and then the byte ranges (offset, length), in that order, never holding the
    file in memory; atomic, like `write_atomic`."""

    def write(tmp: Path) -> None:
        with open(path, "rb") as src, open(tmp, "wb") as out:
            out.write(src.readline())
            for offset, length in ranges:
                out.write(os.pread(src.fileno(), length, offset))

    replace_with(path, write)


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


def format_rows(rows: list[tuple]) -> str:
    """Rows as CSV text (one line each, as `CsvLog` writes them); done where the rows are made, in the workers."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def format_episode_rows(key: tuple, first: int, columns: list[list]) -> str:
    """episodes.csv rows of one task's episodes first, first + 1, ... (columns: return, discounted return, steps,
    goal as lists), byte for byte as `format_rows` writes them at a third of its cost: the key as the csv module
    quotes it, then the numbers as it writes them (repr of a float, decimal of an int)."""
    prefix = format_rows([key])[:-1].replace("%", "%%") + ","
    return "".join(
        map((prefix + "%d,%r,%r,%d,%d\n").__mod__, zip(range(first, first + len(columns[0])), *columns, strict=True))
    )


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
        self.size = path.stat().st_size  # bytes in the file: where the next append starts

    def append(self, text: str) -> tuple[int, int]:
        """Append rows already formatted by `format_rows`, and flush them; returns (offset, length) in bytes."""
        self._file.write(text)
        self._file.flush()
        start, self.size = self.size, self.size + len(text.encode("utf-8"))
        return start, self.size - start

    def sync(self) -> None:
        """Put the rows appended so far on the disk (before a checkpoint that counts them)."""
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def read_csv(
    path: Path, columns: tuple[str, ...] | None = None, kinds: Mapping[str, str] | None = None
) -> dict[str, np.ndarray]:
    """Load a results CSV into one array per column (all columns, or the header must begin with `columns`, after a
    sweep's `point`), each of its kind (`kinds` for a method's columns, see KINDS).

    A missing, truncated or edited file raises MwurlError naming the file and line.
    """
    if not path.is_file():
        raise MwurlError(f"{path}: missing; the results folder is incomplete")
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise MwurlError(f"{path}: empty (no header line); the file was damaged")
            twice = sorted({c for c in header if header.count(c) > 1})
            if twice:
                raise MwurlError(f"{path}:1: column {twice[0]!r} appears twice in the header; the file was edited")
            lead = 1 if header[:1] == ["point"] else 0  # a sweep's files lead with the point
            if columns is not None and tuple(header[lead : lead + len(columns)]) != columns:
                expected = ",".join(columns) if columns else "a header line"
                raise MwurlError(f"{path}:1: unexpected header {header}; expected {expected}")
            all_kinds = {**KINDS, **(kinds or {})}
            fast = _read_columnar(path, header, [all_kinds.get(name, "float") for name in header])
            if fast is not None:
                return fast
            rows = _rows_of(reader, header, path)
    except (UnicodeDecodeError, csv.Error) as e:
        raise MwurlError(f"{path}: not a readable CSV file ({e})") from None
    data: dict[str, np.ndarray] = {}
    for name, column in zip(header, zip(*rows, strict=True) if rows else [()] * len(header), strict=True):
        data[name] = _column(path, name, column, {**KINDS, **(kinds or {})}.get(name, "float"))
    return data


#: Files at least this large are read with polars where it is installed (the parquet extra): the csv module takes
#: about 8 s for 2 million rows, polars' parser under 1 s, with the same values bit for bit (floats are parsed
#: correctly rounded either way; tests/test_export.py compares them).
COLUMNAR_BYTES = 1_000_000


def _read_columnar(path: Path, header: list[str], kinds: list[str]) -> dict[str, np.ndarray] | None:
    """The columns as `read_csv` makes them, parsed by polars; None where polars is not installed, the file is
    small, or anything in it is not as mwurl writes it (the csv module's path then names the line)."""
    if path.stat().st_size < COLUMNAR_BYTES:
        return None
    try:
        import polars as pl
    except ImportError:
        return None
    types = {"text": pl.String, "int": pl.Int64}
    schema = {name: types.get(kind, pl.Float64) for name, kind in zip(header, kinds, strict=True)}
    try:
        frame = pl.read_csv(path, schema=schema, raise_if_empty=False)
    except Exception:  # a row of the wrong length, a value that is not a number, ...
        return None
    data: dict[str, np.ndarray] = {}
    for name, kind in zip(header, kinds, strict=True):
        column = frame.get_column(name)
        if kind == "text":  # as Python strings (an empty field is "" here, not a missing value)
            data[name] = _strings(column.fill_null(""))
            continue
        if kind != "optional" and column.null_count():
            return None
        values = column.rechunk().to_numpy()  # one piece first: several are copied piece by piece, 5x slower
        if kind == "float" and not np.isfinite(values).all():
            return None
        data[name] = values.astype(np.int64 if kind == "int" else np.float64, copy=False)
    return data


def _strings(column: Any) -> np.ndarray:
    """A polars string column as an object array of str, as the csv module's path makes it: through its distinct
    values, so that ten million rows naming a handful of methods hold a handful of str objects, not ten million."""
    import polars as pl

    distinct = column.unique(maintain_order=True)
    try:
        codes = column.replace_strict(distinct, pl.int_range(len(distinct), eager=True), return_dtype=pl.Int64)
    except Exception:  # a polars without replace_strict
        values = column.to_numpy()
        return values if values.dtype == object else values.astype(object)
    return np.array(distinct.to_list(), dtype=object)[codes.to_numpy()]


def _column(path: Path, name: str, column: tuple[str, ...], kind: str) -> np.ndarray:
    """One column's values as an array; a value that is not of its column's kind raises MwurlError at its line."""
    if kind == "text":
        return np.array(column, dtype=object)
    dtype = np.int64 if kind == "int" else np.float64
    optional = kind == "optional"
    text = np.array(column, dtype=str)
    if optional:
        text[text == ""] = "nan"
    try:  # numpy's parser, in C, takes what int() and float() take; the loop below names the line of a bad value
        values = text.astype(dtype) if len(text) else np.zeros(0, dtype)
    except (ValueError, OverflowError):
        pass
    else:
        if dtype is np.int64 or optional:
            return values
        bad = np.flatnonzero(~np.isfinite(values))
        if not len(bad):
            return values
        raise MwurlError(
            f"{path}:{bad[0] + 2}: column {name!r} holds {column[bad[0]]!r}, not a finite number; the "
            "file was edited or damaged"
        )
    convert = int if dtype is np.int64 else float
    values = []
    for j, value in enumerate(column):
        try:
            values.append(dtype(convert(float("nan") if value == "" and optional else value)))
        except (ValueError, OverflowError):
            kind = "an integer" if convert is int else "a number"
            raise MwurlError(f"{path}:{j + 2}: column {name!r} holds {value!r}, not {kind}") from None
    return np.array(values, dtype=dtype)


def write_summary(run_dir: Path, rows: list[dict[str, Any]]) -> Path:
    """Write summary.csv (one row per maze and method) atomically; returns its path."""
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    path = run_dir / SUMMARY_CSV
    write_atomic(path, buf.getvalue())
    return path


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
    _rows: dict[str, dict[tuple, np.ndarray | slice]] = field(
        default_factory=dict, repr=False, compare=False, kw_only=True
    )

    def maze_text(self, maze: str) -> str | None:
        """The maze grid as run (the copy kept in the folder), or None when the folder has none."""
        path = self.path / "mazes" / f"{maze}.txt"
        return path.read_text(encoding="utf-8") if path.is_file() else None

    def rows_of(self, which: str) -> dict[tuple, np.ndarray | slice]:
        """`task_rows(self.episodes or self.evals, (method, maze, seed))`, once per table."""
        if which not in self._rows:
            self._rows[which] = task_rows(getattr(self, which), ("method", "maze", "seed"))
        return self._rows[which]


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def task_rows(table: dict[str, np.ndarray], keys: tuple[str, ...]) -> dict[tuple, np.ndarray | slice]:
    """The rows of each task of a table read back (episodes.csv, evals.csv), in episode order, by the values of its
    `keys` columns (as Python values); tasks in the order they first appear. Rows are a slice where they are one
    block (`column[rows]` is then a view, not a copy), else an array of indices.

    A folder mwurl wrote holds each task's rows in episode order, one after the other (a finished folder after its
    final sort; the audit checks it), so each task is one block: the rows where the episode goes up by one and the
    number keys (seed, point) stay. A block holding two tasks would end on another one than it starts with (a
    task's rows in it are consecutive), so its text keys (method, maze) are compared at its ends alone: passes
    over number columns, none over text. Tables in any other order (rows of tasks interleaved) are sorted first."""
    n = len(table.get("episode", ()))
    if not n:
        return {}
    episode = table["episode"]
    changed = episode[1:] != episode[:-1] + 1
    text = [c for c in keys if table[c].dtype == object]
    for c in keys:
        if c not in text:
            changed |= table[c][1:] != table[c][:-1]
    starts = np.concatenate([[0], np.flatnonzero(changed) + 1])
    ends = np.concatenate([starts[1:], [n]]) - 1
    tasks = [tuple(_plain(v) for v in row) for row in zip(*(table[c][starts] for c in keys), strict=True)]
    same = all((table[c][starts] == table[c][ends]).all() for c in text)
    if same and len(set(tasks)) == len(tasks):
        return {task: slice(int(a), int(b) + 1) for task, a, b in zip(tasks, starts, ends, strict=True)}
    codes = [np.unique(table[c], return_inverse=True)[1] for c in keys]
    order = np.lexsort([episode, *reversed(codes)])
    cut = np.zeros(n - 1, dtype=bool)
    for c in codes:
        cut |= c[order][1:] != c[order][:-1]
    groups = sorted(np.split(order, np.flatnonzero(cut) + 1), key=lambda g: g.min())
    return {tuple(_plain(table[c][g[0]]) for c in keys): g for g in groups}


def load_run(run_dir: Path, kinds: Mapping[str, Mapping[str, str]] | None = None) -> RunData:
    """Load a finished or interrupted results folder; anything missing or corrupt raises MwurlError with its place.

    `kinds`: the column kinds of the methods' logs by file name (methods.column_kinds())."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise MwurlError(f"{run_dir}: {'not a folder' if run_dir.exists() else 'no such results folder'}")
    manifest = read_manifest(run_dir)
    config_path = run_dir / CONFIG_YAML
    if not config_path.is_file():
        raise MwurlError(f"{run_dir}: not a results folder (no {CONFIG_YAML})")
    try:
        config = yaml.safe_load(config_path.read_text(encoding="utf-8"))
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
    )


def _evals(path: Path) -> dict[str, np.ndarray]:
    """evals.csv; one of an earlier folder (format 2) reads with its behaviour columns unknown (NaN)."""
    data = read_csv(path, EVAL_COLUMNS_2)
    for name in EVAL_COLUMNS[len(EVAL_COLUMNS_2) :]:
        data.setdefault(name, np.full(len(data["value"]), np.nan))
    return data
