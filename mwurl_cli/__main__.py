"""The `mwurl` command: take over SIGINT and SIGTERM first (see `signals`), then run the command line."""

from __future__ import annotations

import sys


def main() -> None:
    from mwurl_cli import signals
    from mwurl_cli.trace import moment

    signals.install()
    moment("started")
    code: int | str | None = 0
    try:
        with signals.on_urgent(lambda signum: signals.say("interrupted")):  # what a second signal says, at least
            code = _run()
    except SystemExit as e:
        code = e.code
    finally:
        signals.record_only()  # the command has ended: a late signal is recorded, never acted on, as it shuts down
        moment("ended")
    signum = signals.requested()
    if signum is not None and code in (0, None):
        # A short command (check, show, methods) that finished before it looked at the signal: it was asked to stop.
        sys.stderr.write(signals.stopped_line() + "\n")
        code = signals.exit_code(signum)
    signals.ignore()
    sys.exit(code)


def _run() -> int | None:
    """The command line; a usage error (an unknown option, a value not among an option's choices) is one line."""
    import typer

    from mwurl_cli import signals
    from mwurl_cli.cli import app

    try:
        return app(standalone_mode=False)
    except signals.Stop as e:  # a first signal seen by work that has no line of its own: the one line, its code
        sys.stderr.write(signals.stopped_line() + "\n")
        return signals.exit_code(e.signum)
    except typer.TyperException as e:  # click's usage errors
        where = e.ctx.command_path if getattr(e, "ctx", None) else "mwurl"
        message = " ".join(e.format_message().replace("Value error, ", "").split())
        sys.stderr.write(f"error: {where}: {message} (see {where} --help)\n")
        return getattr(e, "exit_code", 2)
    except typer.Abort:
        sys.stderr.write("aborted\n")
        return 1


if __name__ == "__main__":
    main()
