"""`mwurl export DIR --format parquet`: a results folder's CSVs as Parquet files, for people who load large results
into dataframes (polars, pandas, DuckDB, Spark). The optional extra `pip install 'mwurl[parquet]'` brings polars.

The folder is checked first as `mwurl compare` checks it (every value, every row accounted for), and each column
is written with the type mwurl reads it as: method, maze and text columns as strings, counts as 64-bit integers,
values as 64-bit floats (bit for bit the CSV's), an empty rating or standard error as null.
"""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.integrity import EarlierFolder, FolderLock
from mwurl_cli.methods import column_kinds
from mwurl_cli.results import EPISODE_COLUMNS, EPISODES_CSV, EVAL_COLUMNS_2, EVALS_CSV, KINDS, read_csv

FORMATS = ("parquet",)


def export_folder(run_dir: Path, out_dir: Path | None = None, fmt: str = "parquet") -> tuple[list[Path], list[str]]:
    """Write every CSV of `run_dir` as `<out_dir>/<name>.parquet` (default `run_dir/parquet`); returns the files
    written and notes (such as a folder of an earlier mwurl, exported without its row audit)."""
    from mwurl_cli.audit import audit_folder
    from mwurl_cli.results import load_run

    if fmt not in FORMATS:
        raise MwurlError(f"--format {fmt}: must be one of {', '.join(FORMATS)}")
    try:
        import polars as pl
    except ImportError:
        raise MwurlError("mwurl export --format parquet needs polars: pip install 'mwurl[parquet]'") from None
    run = load_run(Path(run_dir), column_kinds())  # every value, each bad one named with its line
    out_dir = Path(out_dir) if out_dir is not None else Path(run_dir) / "parquet"
    notes = []
    inside = out_dir.resolve().is_relative_to(Path(run_dir).resolve())
    with FolderLock(run_dir) if inside else nullcontext():
        try:
            audit_folder(Path(run_dir), values=False, runnable=False, locked_here=inside)
        except EarlierFolder as e:
            notes.append(str(e))
        out_dir.mkdir(parents=True, exist_ok=True)
        written = []
        kinds = column_kinds()
        for name in [EPISODES_CSV, EVALS_CSV, *run.extras]:
            path = Path(run_dir) / name
            prefix = {EPISODES_CSV: EPISODE_COLUMNS, EVALS_CSV: EVAL_COLUMNS_2}.get(name)
            table = read_csv(path, prefix, kinds.get(name))
            frame = pl.DataFrame({c: _series(pl, c, v, {**KINDS, **kinds.get(name, {})}) for c, v in table.items()})
            target = out_dir / f"{Path(name).stem}.parquet"
            frame.write_parquet(target)
            written.append(target)
    return written, notes


def _series(pl, name: str, values: np.ndarray, kinds: dict[str, str]):
    kind = kinds.get(name, "float")
    if kind == "text":
        return pl.Series(name, values.tolist(), dtype=pl.String)
    if kind == "optional":
        return pl.Series(name, values, dtype=pl.Float64, nan_to_null=True)
    return pl.Series(name, values, dtype=pl.Int64 if values.dtype.kind == "i" else pl.Float64)
