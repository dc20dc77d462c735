"""The folder's CSV files written and read: rows formatted where they are made, appended and flushed by the one
writer, and read back into one typed array per column (by polars where it is installed, else the csv module),
every bad value named with its line."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.files import write_atomic
from mwurl_cli.folder.layout import KINDS, SUMMARY_CSV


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
        """Put the rows appended so far on the disk (before a checkpoint that counts them); closed, it is there."""
        if not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())

    def close(self) -> None:
        """Closed after its rows are put on the disk (see `sync`)."""
        try:
            self.sync()
        finally:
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


#: polars parses a file in pieces of about this many bytes, each into the columns made for the whole file: the
#: memory is the columns and one piece. Reading a 2-million-row episodes.csv (84 MB) this way peaks at 278 MB and
#: takes 1.5 s; parsing it at once held polars' whole frame beside the columns: 460 MB, 0.9 s.
PIECE_BYTES = 8 << 20


def _read_columnar(path: Path, header: list[str], kinds: list[str]) -> dict[str, np.ndarray] | None:
    """The columns as `read_csv` makes them, parsed by polars piece by piece; None where polars is not installed,
    the file is small, or anything in it is not as mwurl writes it (the csv module's path then names the line)."""
    if path.stat().st_size < COLUMNAR_BYTES:
        return None
    try:
        import polars as pl
    except ImportError:
        return None
    types = {"text": pl.String, "int": pl.Int64}
    schema = {name: types.get(kind, pl.Float64) for name, kind in zip(header, kinds, strict=True)}
    columns = _Columns(header, kinds, _count_rows(path))
    with open(path, "rb") as f:
        head = f.readline()
        while piece := f.read(PIECE_BYTES):
            piece += f.readline()  # to the end of the line the piece ends in
            try:
                frame = pl.read_csv(head + piece, schema=schema, raise_if_empty=False)
            except Exception:  # a row of the wrong length, a value that is not a number, ...
                return None
            if not columns.add(frame):
                return None
    return columns.arrays()


def _count_rows(path: Path) -> int:
    """The lines after the header (a last one without its newline counted)."""
    lines, last = 0, b"\n"
    with open(path, "rb") as f:
        while piece := f.read(PIECE_BYTES):
            lines, last = lines + piece.count(b"\n"), piece[-1:]
    return lines - 1 + (last != b"\n")


class _Columns:
    """One array per column for the whole file, filled piece by piece: numbers in place, text as codes into the
    distinct values (so ten million rows naming a handful of methods hold a handful of str objects)."""

    def __init__(self, header: list[str], kinds: list[str], rows: int):
        self.kinds, self.at, self.rows = dict(zip(header, kinds, strict=True)), 0, rows
        self.data = {
            name: np.empty(rows, np.int32 if kind == "text" else np.int64 if kind == "int" else np.float64)
            for name, kind in self.kinds.items()
        }
        self.distinct: dict[str, dict[str, int]] = {n: {} for n, k in self.kinds.items() if k == "text"}

    def add(self, frame: Any) -> bool:
        """A piece's rows in place; False for what the csv module's path must name (a missing or non-finite value,
        more rows than counted)."""
        n = frame.height
        if self.at + n > self.rows:
            return False
        for name, kind in self.kinds.items():
            column = frame.drop_in_place(name)
            if kind == "text":  # an empty field is "" here, not a missing value
                self.data[name][self.at : self.at + n] = self._codes(name, column.fill_null(""))
                continue
            if kind != "optional" and column.null_count():
                return False
            values = column.rechunk().to_numpy()
            if kind == "float" and not np.isfinite(values).all():
                return False
            self.data[name][self.at : self.at + n] = values
        self.at += n
        return True

    def _codes(self, name: str, column: Any) -> np.ndarray:
        import polars as pl

        known = self.distinct[name]
        values = column.unique(maintain_order=True).to_list()  # a handful: the piece's methods, its mazes
        for value in values:
            known.setdefault(value, len(known))
        codes = [known[v] for v in values]
        return column.replace_strict(values, codes, return_dtype=pl.Int32).to_numpy()

    def arrays(self) -> dict[str, np.ndarray] | None:
        if self.at != self.rows:
            return None
        out = {}
        for name, kind in self.kinds.items():
            if kind == "text":
                out[name] = np.array(list(self.distinct[name]), dtype=object)[self.data[name]]
            else:
                out[name] = self.data[name]
        return out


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
    return write_table(run_dir / SUMMARY_CSV, rows)


def write_table(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Write rows (mappings with the first row's keys) as a CSV file, whole; returns its path."""
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    write_atomic(path, buf.getvalue())
    return path
