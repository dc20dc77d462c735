"""The one user-facing error of mwurl: bad mazes, configs, feedback and results folders."""


class MwurlError(Exception):
    """A problem with what the user gave mwurl; the message says what is wrong, where, and what to change.

    The CLI prints it as one ``error: ...`` line and exits with code 2; line breaks from user text are escaped so the
    message stays one line. Any other exception is a bug.
    """

    def __init__(self, message: str):
        super().__init__(message.replace("\r", "\\r").replace("\n", "\\n"))
