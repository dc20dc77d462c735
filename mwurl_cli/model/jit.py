"""The kernels' one registry: `njit` records a kernel, and numba is imported at the first call of any kernel.

A command that runs no kernel (`mwurl check`, `compare`, `status`, `ls`, the main process of `mwurl run --jobs 2`,
which only plans, hands out tasks and writes) never pays numba's import, about 0.4 s on this project's machine.

`njit(**options)` returns a `Kernel`: the Python function, its numba options and, from the first call of any kernel
on, its numba dispatcher, to which every call goes. At that first call, `compile_all` makes a dispatcher for every
kernel recorded so far. numba resolves the kernels a kernel calls from its globals when it compiles it, so each
dispatcher is made from a copy of its function whose globals are a copy of its module's with every `Kernel` in it
replaced by that kernel's dispatcher; modules themselves are never changed, and a kernel held anywhere (a module, a
container, a default argument) forwards its calls. Numbers, caching and `NUMBA_DISABLE_JIT=1` are numba's own.

numba's cache goes to a folder of the user's (see `cache_folder`), never beside the installed package: a
site-packages folder may be read-only or shared, and files left there outlive an uninstall.
"""

from __future__ import annotations

import os
import sys
import threading
import time
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

_kernels: list[Kernel] = []
_numba: Any = None
_lock = threading.RLock()  # a Dask worker's threads may call their first kernels at once


def njit(**options: Any) -> Callable[[Callable], Kernel]:
    """As `numba.njit(**options)`, recorded in the registry: the dispatcher is made at the first kernel call."""

    def wrap(fn: Callable) -> Kernel:
        kernel = Kernel(fn, options)
        with _lock:
            _kernels.append(kernel)
        return kernel

    return wrap


class Kernel:
    """A recorded kernel: calls (and a dispatcher's attributes) go to its numba dispatcher, made on first use."""

    def __init__(self, fn: Callable, options: dict[str, Any]):
        self.fn, self.options, self.dispatcher = fn, options, None
        self.__name__, self.__qualname__, self.__doc__ = fn.__name__, fn.__qualname__, fn.__doc__
        self.__module__, self.__wrapped__ = fn.__module__, fn

    def __call__(self, *args: Any) -> Any:
        if self.dispatcher is None:
            compile_all()
        return self.dispatcher(*args)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("fn", "options", "dispatcher"):
            raise AttributeError(name)
        if self.dispatcher is None:
            compile_all()
        return getattr(self.dispatcher, name)


def compile_all() -> None:
    """Import numba (its cache in `cache_folder()`) and make a dispatcher for every kernel that has none yet."""
    global _numba
    with _lock:
        if _numba is None:
            _numba = _import_numba()
        fresh = [k for k in _kernels if k.dispatcher is None]
        copies = [_copy(k.fn) for k in fresh]
        for kernel, copy in zip(fresh, copies, strict=True):
            kernel.dispatcher = _numba.njit(**kernel.options)(copy)
        for copy in copies:  # every dispatcher exists now; numba reads these globals when it compiles, later
            scope = copy.__globals__
            for name, value in scope.items():
                if type(value) is Kernel:
                    scope[name] = value.dispatcher


def _import_numba() -> Any:
    os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_folder()))
    import numba
    import numba.core.event

    if numba.config.CACHE_DIR != os.environ["NUMBA_CACHE_DIR"]:
        numba.config.reload_config()  # numba was imported before mwurl chose its cache folder
    numba.core.event.register("numba:compile", _compile_timer(numba.core.event.Listener))
    return numba


def _copy(fn: Callable) -> Callable:
    """`fn` with a copy of its module's globals, for numba to read the kernels it calls from."""
    copy = types.FunctionType(fn.__code__, dict(fn.__globals__), fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__, copy.__module__, copy.__doc__ = fn.__qualname__, fn.__module__, fn.__doc__
    copy.__kwdefaults__ = fn.__kwdefaults__
    return copy


def cache_folder() -> Path:
    """Where numba keeps mwurl's compiled kernels: $NUMBA_CACHE_DIR if set, else mwurl/numba in the user's cache
    folder ($XDG_CACHE_HOME or ~/.cache on Linux, ~/Library/Caches on macOS, %LOCALAPPDATA% on Windows)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    if sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    elif sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "mwurl" / "numba"


def _fingerprint() -> str:
    """The source files of every recorded kernel as they are now (path, modification time, size): numba's cache
    holds a kernel for as long as its file is unchanged."""
    import hashlib

    files = sorted({k.fn.__code__.co_filename for k in _kernels})
    stamps = [(f, os.stat(f).st_mtime_ns, os.stat(f).st_size) for f in files if os.path.exists(f)]
    return hashlib.sha256(repr(stamps).encode()).hexdigest()[:16]


def _marker() -> Path:
    return cache_folder() / f"mwurl-ready-{_fingerprint()}"


def cache_is_warm() -> bool:
    """Whether the kernels of these source files were compiled into the cache before (a run warmed them up)."""
    return _marker().exists()


def mark_warm() -> None:
    """Record that the cache holds the kernels of these source files (after a warm-up); best effort."""
    try:
        _marker().parent.mkdir(parents=True, exist_ok=True)
        _marker().touch()
    except OSError:
        pass


#: Seconds numba has spent compiling in this process: outermost compilations only (a kernel compiles the kernels it
#: calls inside its own compilation); loading a kernel from the cache is not compiling.
_compiled = {"depth": 0, "since": 0.0, "total": 0.0}


def _compile_timer(listener: type) -> Any:
    class CompileTimer(listener):
        def on_start(self, event: Any) -> None:
            if _compiled["depth"] == 0:
                _compiled["since"] = time.perf_counter()
            _compiled["depth"] += 1

        def on_end(self, event: Any) -> None:
            _compiled["depth"] -= 1
            if _compiled["depth"] == 0:
                _compiled["total"] += time.perf_counter() - _compiled["since"]

    return CompileTimer()


def compile_seconds() -> float:
    """Seconds spent compiling kernels in this process so far (0 while numba is not imported)."""
    return _compiled["total"]
