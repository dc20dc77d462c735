"""numba for the kernel modules, and where its cache lives.

Laziness is by structure: compiled code lives in kernel modules of its own (`model.kernels`, the building blocks;
`model.exact`, the exact evaluation; `methods.kernels.*`, one per method), which import numba through `njit` here
and are imported only where a kernel is about to run (a method's `run_episodes`, `evaluate_policy`), through
`kernel_module`: its first call imports the module, later calls are one look-up in `sys.modules` (a function-level
`from ... import` costs about 1 us a call, which short rounds of reward-experts felt). A command that
runs no kernel (`mwurl check`, `compare`, `status`, `ls`, the main process of `mwurl run --jobs 2`, which only
plans, hands out tasks and writes) never imports numba, about 0.4 s on this project's machine. numba resolves the
kernels a kernel calls from its own module's globals, as in any numba code: nothing is copied or rewritten.

numba's cache goes to a folder of the user's (see `cache_folder`), never beside the installed package: a
site-packages folder may be read-only or shared, and files left there outlive an uninstall.
"""

from __future__ import annotations

import importlib
import os
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

_numba: Any = None
_lock = threading.Lock()  # a Dask worker's threads may import their first kernel module at once
#: The package's modules of compiled code, relative to it (see the module): their files decide whether numba's
#: cache holds mwurl's kernels (`cache_is_warm`).
KERNEL_FILES = ("model/kernels.py", "model/exact.py", "methods/kernels/*.py")


def kernel_module(name: str) -> ModuleType:
    """The module of compiled code `name` (dotted), imported (with numba) at its first use."""
    module = sys.modules.get(name)
    if module is None or getattr(module.__spec__, "_initializing", False):  # another thread may be importing it
        module = importlib.import_module(name)  # which waits for that thread, as an import statement does
    return module


def njit(**options: Any) -> Callable[[Callable], Any]:
    """numba.njit(**options), numba imported (with its cache in `cache_folder()`) at the first kernel defined."""
    return numba_module().njit(**options)


def numba_module() -> Any:
    """numba, imported once, its cache set to `cache_folder()` and its compilations timed (`compile_seconds`)."""
    global _numba
    with _lock:
        if _numba is None:
            os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_folder()))
            import numba
            import numba.core.event

            if numba.config.CACHE_DIR != os.environ["NUMBA_CACHE_DIR"]:
                numba.config.reload_config()  # numba was imported before mwurl chose its cache folder
            numba.core.event.register("numba:compile", _compile_timer(numba.core.event.Listener))
            _numba = numba
    return _numba


def cache_folder() -> Path:
    """Where numba keeps mwurl's compiled kernels: $NUMBA_CACHE_DIR if set, else mwurl/numba in the user's cache
    folder ($XDG_CACHE_HOME or ~/.cache on Linux, ~/Library/Caches on macOS, %LOCALAPPDATA% on Windows)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    return user_cache() / "numba"


def user_cache() -> Path:
    """mwurl's folder in the user's cache folder ($XDG_CACHE_HOME or ~/.cache on Linux, ~/Library/Caches on macOS,
    %LOCALAPPDATA% on Windows): numba's kernels, generated mazes."""
    if sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    elif sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "mwurl"


def _fingerprint() -> str:
    """The kernel modules' files as they are now (path, modification time, size): numba's cache holds a kernel for
    as long as its file is unchanged. Read from the disk, without importing them."""
    import hashlib

    package = Path(__file__).resolve().parent.parent
    files = sorted(p for pattern in KERNEL_FILES for p in package.glob(pattern))
    stamps = [(str(f), f.stat().st_mtime_ns, f.stat().st_size) for f in files]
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
