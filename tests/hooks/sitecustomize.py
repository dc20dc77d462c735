"""The test harness's hook into every Python process a test starts with this folder on its PYTHONPATH (conftest's
`spawn` puts it there, see tests/moments.py): Python imports `sitecustomize` at start-up, and this one installs an
audit hook on mwurl's trace (`mwurl_cli.trace`). With MWURL_TEST_MOMENTS set it says each moment on stderr as
"moment: NAME", so that a test waits for the line instead of guessing a delay; with MWURL_TEST_HOLD set to a
moment's name the command also waits there until a signal comes, so that the test's signal lands at that moment
exactly. mwurl itself reads none of these variables."""

import os
import sys


def _hold() -> None:
    """Wait, without polling, until a signal has asked the command to stop: mwurl's handler says the moment
    "signal N", on which `_hook` writes to a pipe that this waits on (a signal that came before is seen at once)."""
    import select

    from mwurl_cli import signals

    if signals.requested() is None:
        select.select([_WAKE[0]], [], [], 600)  # a test that never sends its signal must not hang the command forever


def _hook(event: str, args: tuple) -> None:
    if event != "mwurl.moment":
        return
    os.write(2, f"moment: {args[0]}\n".encode())
    if args[0].startswith("signal "):
        os.write(_WAKE[1], b"s")
    if os.environ.get("MWURL_TEST_HOLD") == args[0]:
        _hold()


if os.environ.get("MWURL_TEST_MOMENTS"):
    _WAKE = os.pipe()  # written when a signal comes (see `_hold`)
    sys.addaudithook(_hook)
