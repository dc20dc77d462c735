"""The environment of a command whose moments a test or a benchmark watches: the harness's hook on its PYTHONPATH
(tests/hooks/sitecustomize.py) and MWURL_TEST_MOMENTS set, so that it says them on stderr."""

from __future__ import annotations

import os
from pathlib import Path

HOOKS = Path(__file__).resolve().parent / "hooks"


def traced(env: dict[str, str] | None = None) -> dict[str, str]:
    """`env` (default: this process's, without MWURL_ variables) with the hook installed and the moments said."""
    base = {k: v for k, v in os.environ.items() if not k.startswith("MWURL_")} if env is None else dict(env)
    path = os.pathsep.join(p for p in (str(HOOKS), base.get("PYTHONPATH", "")) if p)
    return {**base, "PYTHONPATH": path, "MWURL_TEST_MOMENTS": "1"}
