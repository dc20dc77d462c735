"""SIGINT and SIGTERM for a whole mwurl command: the first asks the work to stop where it is safe, the second stops now.

No exception may be raised inside a compiled call (numba turns it into a `SystemError`) or inside the compiler (it
is swallowed by a ctypes callback). So the handler only records the signal; the runner calls `check()` between
kernel calls (chunks are at most about half a second) and between figures, and stops there. Around a blocking read
(a prompt waiting for a person) `interruptible()` lets the handler raise at once.

A second signal does not wait: the callbacks registered with `on_urgent` (the writer marks its manifest
interrupted and ends its workers; the command prints its one line) run in the handler, and the process exits with
128 + signum. Everything a folder holds stays resumable: rows are appended whole or cut short at the end of a file
(dropped on resume), checkpoints and the manifest are replaced atomically.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from mwurl_cli.trace import moment

HANDLED = (signal.SIGINT, signal.SIGTERM)


class Stop(Exception):
    """The command was asked to stop by `signum` (SIGINT or SIGTERM); raised by `check()` between kernel calls."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _State:
    """The process's signal state: one instance, `_state`."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.immediate = 0
        self.said = False
        self.urgent: list[Callable[[int], None]] = []
        self.lines: list[str] = []  # what a stop means at this moment, innermost last (see `saying`)
        self.line: str | None = None  # the innermost of them when the first signal came


_state = _State()


def install() -> None:
    """Take over SIGINT and SIGTERM for the rest of the process (the CLI does this first thing)."""
    for s in HANDLED:
        signal.signal(s, _handle)


def record_only() -> None:
    """From now on SIGINT and SIGTERM are only recorded (the command has decided how it ends, and the interpreter is
    shutting down, where nothing may be raised): a signal that comes after the work still gives the exit code of a
    stopped command (see `requested`)."""
    for s in HANDLED:
        signal.signal(s, _record)


def ignore() -> None:
    """Ignore SIGINT and SIGTERM from now on: the exit code is decided, and the interpreter's shutdown (which puts a
    Python handler back to the default, so that a signal would kill it) must not be cut short."""
    for s in HANDLED:
        signal.signal(s, signal.SIG_IGN)


def _record(signum: int, frame: Any) -> None:
    moment(f"signal {signum}")  # a signal came, whatever it now means (see `_handle`)
    if _state.signum is None:
        _state.signum = signum


def requested() -> int | None:
    """The signal that asked the command to stop, or None."""
    return _state.signum


def check() -> None:
    """Raise `Stop` if a signal has asked the command to stop; call it only where no compiled code is running."""
    if _state.signum is not None:
        raise Stop(_state.signum)


@contextmanager
def interruptible() -> Iterator[None]:
    """A blocking read (a prompt waiting for a person) where the first signal raises `Stop` at once. Nothing more:
    in other Python code the handler may run inside a weakref or GC callback, which swallows the exception."""
    _state.immediate += 1
    try:
        check()
        yield
    finally:
        _state.immediate -= 1


@contextmanager
def on_urgent(callback: Callable[[int], None]) -> Iterator[None]:
    """Run `callback(signum)` if a second signal stops the process while this block runs (latest first)."""
    _state.urgent.append(callback)
    try:
        yield
    finally:
        _state.urgent.remove(callback)


@contextmanager
def saying(line: str) -> Iterator[None]:
    """While this block runs, `line` is what a stop means (the run's folder, what is kept): a command that ends on its
    own after a first signal came here prints it (see `stopped_line`) instead of a bare "interrupted"."""
    _state.lines.append(line)
    try:
        yield
    finally:
        _state.lines.remove(line)


def stopped_line() -> str:
    """The line for a command that finished after a signal asked it to stop (`saying`'s, where one was active)."""
    return _state.line or "interrupted"


def say(line: str) -> None:
    """From an urgent callback: the one line the stopped command prints (the first callback to say wins)."""
    if not _state.said:
        _state.said = True
        os.write(2, (line + "\n").encode("utf-8", "replace"))


def exit_code(signum: int) -> int:
    """What a shell expects of a process stopped by `signum`: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + int(signum)


def _handle(signum: int, frame: Any) -> None:
    moment(f"signal {signum}")
    if _state.signum is None:
        _state.signum = signum
        _state.line = _state.lines[-1] if _state.lines else None
        if _state.immediate:
            raise Stop(signum)
        return
    moment("stopping now")
    for callback in reversed(list(_state.urgent)):
        try:
            callback(signum)
        except BaseException:  # noqa: BLE001 - the process ends now whatever a callback does
            pass
    os._exit(exit_code(signum))
