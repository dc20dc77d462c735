"""One owner at a time: the advisory lock a writing mwurl process holds on a results folder, and who holds it."""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import time
from pathlib import Path

from mwurl_cli.errors import MwurlError

LOCK = ".owner.lock"


class FolderLock:
    """An exclusive, advisory lock on a results folder, held by one mwurl process while it writes there.

    The lock file names its owner (pid, host, command); the lock itself is the kernel's `flock`, so it is released
    on every exit, SIGKILL included, and a file left by a dead owner is recognised as stale and taken over.
    """

    def __init__(self, run_dir: Path, command: str = ""):
        self.path, self.command, self._fd = Path(run_dir) / LOCK, command, None

    def acquire(self) -> FolderLock:
        check_lock_file(self.path.parent)
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise MwurlError(f"{self.path.parent}: cannot take the folder ({e.strerror or e})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as e:
                os.close(fd)
                if e.errno not in (errno.EAGAIN, errno.EACCES):
                    raise MwurlError(f"{self.path.parent}: cannot lock the folder ({e.strerror or e})") from None
                raise MwurlError(
                    f"{self.path.parent}: in use by {describe_owner(self.path)}; wait for it to end, or "
                    "stop it (what it wrote stays resumable)"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:  # else the owner removed the file between our open and our lock: try again on the new one
                break
            os.close(fd)
        owner = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": self.command,
            "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(owner) + "\n").encode(), 0)
        except OSError as e:  # a full disk: the lock cannot name its owner; the file it made goes again
            self.path.unlink(missing_ok=True)
            os.close(fd)
            raise MwurlError(
                f"{self.path.parent}: cannot take the folder ({e.strerror or e}); nothing was changed"
            ) from None
        self._fd = fd
        return self

    def moved_to(self, run_dir: Path) -> None:
        """The folder was renamed while locked (a new run's folder is made under a temporary name)."""
        self.path = Path(run_dir) / LOCK

    def where(self) -> Path | None:
        """The folder the held lock file is in now, wherever the folder was moved (Linux), or None when the lock
        file was removed or this system cannot tell."""
        if self._fd is None:
            return None
        try:
            target = os.readlink(f"/proc/self/fd/{self._fd}")
        except OSError:
            return None
        return None if target.endswith(" (deleted)") else Path(target).parent

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire() if self._fd is None else self

    def __exit__(self, *exc: object) -> None:
        self.release()


def check_lock_file(run_dir: Path) -> None:
    """Refuse a folder whose lock file is something else (a directory, a link): nothing could take it."""
    path = Path(run_dir) / LOCK
    if path.is_symlink() or (path.exists() and not path.is_file()):
        kind = "a link" if path.is_symlink() else "a directory" if path.is_dir() else "not a regular file"
        raise MwurlError(f"{path}: {kind}, not mwurl's lock file; remove it, then run the command again")


def describe_owner(lock_path: Path) -> str:
    """'mwurl (pid 123 on host, since ...: mwurl run ...)' from a lock file, as well as it can be read."""
    try:
        owner = json.loads(lock_path.read_text(encoding="utf-8"))
        return (
            f"another mwurl (pid {owner['pid']} on {owner['host']}, since {owner['since']}: "
            f"{owner.get('command') or 'mwurl'})"
        )
    except (OSError, ValueError, KeyError, TypeError):
        return "another mwurl process"


def owner_of(run_dir: Path) -> str | None:
    """Who holds the folder's lock now, or None when no live process does."""
    path = Path(run_dir) / LOCK
    if not path.is_file():
        return None
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return None
    except OSError:
        return describe_owner(path)
    finally:
        os.close(fd)
