"""`njit` that imports numba at the first call of a kernel, not when the module defining it is imported.

A process that runs no kernel (the main process of `mwurl run --jobs 2`, which only plans, hands out tasks and
writes; `mwurl compare DIR`, `check`, `export`) then never pays numba's import, about 0.2 s. The first call of any
kernel imports numba, makes every kernel defined so far a numba dispatcher with its own options, and puts each in
the place of its stand-in in every module that holds one, so that kernels calling kernels compile against
dispatchers (numba reads a kernel's globals when it compiles it); a kernel defined after that is a dispatcher at
once. Numbers, caching and `NUMBA_DISABLE_JIT=1` are numba's own.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Any

_pending: list[_Kernel] = []
_numba: Any = None
_lock = threading.Lock()  # a Dask worker's threads may call their first kernels at once


def njit(**options: Any) -> Callable[[Callable], Any]:
    """As `numba.njit(**options)`: a stand-in until the first kernel call, then the dispatcher."""

    def wrap(fn: Callable) -> Any:
        with _lock:  # a module imported while another thread makes the pending kernels real
            if _numba is None:
                kernel = _Kernel(fn, options)
                _pending.append(kernel)
                return kernel
        return _numba.njit(**options)(fn)

    return wrap


class _Kernel:
    """A kernel before numba is imported; called from Python (or asked for a dispatcher's attribute), it makes
    every pending kernel real and passes the call on."""

    def __init__(self, fn: Callable, options: dict[str, Any]):
        self.fn, self.options, self.real = fn, options, None
        self.__name__, self.__doc__, self.__module__ = fn.__name__, fn.__doc__, fn.__module__

    def __call__(self, *args: Any) -> Any:
        if _numba is None:
            compile_all()
        return self.real(*args)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        if _numba is None:
            compile_all()
        return getattr(self.real, name)


def compile_all() -> None:
    """Import numba, make every pending kernel a dispatcher and swap it in wherever a module holds its stand-in;
    only then is a kernel called (its callees must be dispatchers when numba compiles it)."""
    global _numba
    import numba

    with _lock:
        if _numba is not None:
            return
        for kernel in _pending:
            kernel.real = numba.njit(**kernel.options)(kernel.fn)
        for module in list(sys.modules.values()):
            names = getattr(module, "__dict__", None)
            if not isinstance(names, dict):
                continue
            for name, value in list(names.items()):
                if type(value) is _Kernel:
                    names[name] = value.real
        _pending.clear()
        _numba = numba
