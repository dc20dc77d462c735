"""Reading a JSON file bounded, and writing a file whole: a temporary file beside it, flushed to the disk, renamed
over it, and the rename itself made durable (the folder fsynced), so that a reader, a kill or a power cut sees the
old file or the new one, never half.

`write_atomic` is for a results folder's own files (the run decides what a failure means); `write_output` is for
what a command writes for a person (a report, a figure, an export): the target is checked first (a folder, a FIFO,
a device is refused: opening one could block or write nowhere), and a failure is one MwurlError that names the file
and says that nothing was written.
"""

from __future__ import annotations

import glob
import json
import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mwurl_cli.errors import ENVIRONMENT, MwurlError, environment_error, printable


def temporary(path: Path) -> Path:
    """The temporary file beside `path` that a write goes through (hidden, named by this process, short enough for
    any name a folder may hold)."""
    return path.with_name(f".{path.name[:180]}.{os.getpid()}.tmp")


def leftovers(path: Path) -> list[Path]:
    """The temporary files beside `path` that writes by any process left (a process killed while it wrote)."""
    return list(path.parent.glob(f".{glob.escape(path.name[:180])}.*.tmp"))


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write `data` to `path` whole (see the module); an OSError is raised as it came, with nothing left behind."""
    replace_with(path, lambda tmp: tmp.write_bytes(data.encode("utf-8") if isinstance(data, str) else data))


def replace_with(path: Path, write: Callable[[Path], object]) -> None:
    """`write(tmp)` makes the new file at a temporary path, which is then flushed, renamed over `path` and its folder
    fsynced; on any failure the temporary file is removed and the exception raised on."""
    tmp = temporary(path)
    try:
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
        sync_folder(path.parent)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a full disk leaves no partial file behind
        raise


def sync_folder(folder: Path) -> None:
    """fsync a folder, so that a rename or a new file in it survives a power cut (best effort where a file system
    cannot sync a folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def check_target(path: Path, what: str) -> None:
    """Refuse, in one line, a target that is not a file a write could replace: a folder, a FIFO (opening it waits
    for a reader forever), a device, a socket, a path under a file, a name too long."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as e:
        raise MwurlError(f"{path}: cannot write the {what} there ({_reason(e)}); nothing was written") from None
    if stat.S_ISDIR(mode):
        raise MwurlError(f"{path}: is a folder; give the {what} a file name")
    if not stat.S_ISREG(mode):
        kind = (
            "a FIFO"
            if stat.S_ISFIFO(mode)
            else "a device"
            if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
            else "not a file"
        )
        raise MwurlError(f"{path}: is {kind}, not a file; give the {what} a file name")


def write_output(path: Path, write: Callable[[Path], object], what: str) -> Path:
    """Write a person's file (a report, a figure, an export) whole through `write(tmp)`: the target checked
    (`check_target`), its folder made, any failure of the machine one MwurlError (see the module). Returns `path`."""
    path = Path(path)
    check_target(path, what)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        replace_with(path, write)
    except OSError as e:
        if environment_error(e) is None and not isinstance(e, (FileNotFoundError, FileExistsError)):
            raise
        raise MwurlError(f"{path}: cannot write the {what} ({_reason(e)}); nothing was written") from None
    return path


def _reason(e: OSError) -> str:
    import errno

    name = errno.errorcode.get(e.errno or 0, "")
    return ENVIRONMENT.get(name) or printable(e.strerror or str(e))


def read_json(path: Path, limit: int) -> Any:
    """A JSON file of at most `limit` bytes; ValueError (with why) for one that is larger, not JSON, not UTF-8 or
    nested too deeply to read, OSError for one that cannot be read."""
    chunks, size = [], 0
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):  # never f.read(limit): that would set aside `limit` bytes at once
            size += len(chunk)
            if size > limit:
                raise ValueError(f"larger than {limit:,} bytes")
            chunks.append(chunk)
    data = b"".join(chunks)
    try:
        return json.loads(data.decode("utf-8"))
    except RecursionError:
        raise ValueError("nested too deeply") from None
