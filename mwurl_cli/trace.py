"""The moments of a command, as a trace it emits and never interprets: `moment(name)` raises the audit event
`mwurl.moment` with the moment's name (start-up, waiting for a cluster, the folder made, the kernels, a task, a
kernel call and its return, a checkpoint written, a task done, the summary, the drawing and each figure, each
signal, stopping now, the end).

An audit hook (`sys.addaudithook`) sees them; none is installed by mwurl, so they cost one check in C each. The test
harness installs one (tests/hooks/sitecustomize.py) to say the moments on stderr, so that a test waits for a line
instead of guessing a delay, and to hold a command at one until a signal comes.
"""

from __future__ import annotations

import sys

EVENT = "mwurl.moment"


def moment(name: str) -> None:
    """Say that the command reached `name` (see the module)."""
    sys.audit(EVENT, name)
