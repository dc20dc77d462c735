"""The `mwurl` command: take over SIGINT and SIGTERM first (see `signals`), then run the command line."""

from __future__ import annotations

import sys


def main() -> None:
    from mwurl_cli import signals

    signals.install()
    code: int | str | None = 0
    try:
        with signals.on_urgent(lambda signum: signals.say("interrupted")):  # what a second signal says, at least
            from mwurl_cli.cli import app

            app()  # typer's standalone mode ends in SystemExit, with the command's exit code
    except SystemExit as e:
        code = e.code
    finally:
        signals.ignore()  # the command has ended: a late signal must not kill the interpreter as it shuts down
    signum = signals.requested()
    if signum is not None and code in (0, None):
        # A short command (check, show, methods) that finished before it looked at the signal: it was asked to stop.
        sys.stderr.write("interrupted\n")
        code = signals.exit_code(signum)
    sys.exit(code)


if __name__ == "__main__":
    main()
