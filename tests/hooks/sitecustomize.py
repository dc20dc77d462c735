"""The test harness's hook into every Python process a test starts with this folder on its PYTHONPATH (conftest's
`spawn` puts it there, see tests/moments.py): Python imports `sitecustomize` at start-up, and this one installs an
audit hook on mwurl's trace (`mwurl_cli.trace`). With MWURL_TEST_MOMENTS set it says each moment on stderr as
"moment: NAME", so that a test waits for the line instead of guessing a delay; with MWURL_TEST_HOLD set to a
moment's name the command also waits there until a signal comes, so that the test's signal lands at that moment
exactly. mwurl itself reads none of these variables."""

import os
import sys


def _hold() -> None:
    import time

    from mwurl_cli import signals

    until = time.monotonic() + 600  # a test that never sends its signal must not hang the command forever
    while signals.requested() is None and time.monotonic() < until:
        time.sleep(0.01)


def _hook(event: str, args: tuple) -> None:
    if event != "mwurl.moment":
        return
    os.write(2, f"moment: {args[0]}\n".encode())
    if os.environ.get("MWURL_TEST_HOLD") == args[0]:
        _hold()


if os.environ.get("MWURL_TEST_MOMENTS"):
    sys.addaudithook(_hook)
