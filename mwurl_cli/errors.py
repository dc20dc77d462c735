"""The one user-facing error of mwurl (bad mazes, configs, feedback and results folders), and `printable`: text that
came from a file shown as text, never as terminal control."""

from __future__ import annotations

import re

#: Characters a terminal acts on instead of showing: C0 and C1 controls, DEL, and the bidirectional formatting
#: characters (U+202E turns the rest of a line around). Tab is among them: a message is one line of plain text.
CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def printable(text: str) -> str:
    """`text` with every control character (see CONTROL) written as its escape (\\x1b, \\n, \\u202e): a name read
    from a folder reaches a terminal, a log or a page as the characters it holds, never as an escape sequence."""
    return CONTROL.sub(_escape, str(text))


def _escape(match: re.Match) -> str:
    ch = match.group()
    named = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}
    return named.get(ch) or (f"\\x{ord(ch):02x}" if ord(ch) < 0x100 else f"\\u{ord(ch):04x}")


class MwurlError(Exception):
    """A problem with what the user gave mwurl; the message says what is wrong, where, and what to change.

    The CLI prints it as one ``error: ...`` line and exits with code 2; control characters from user text (line
    breaks, escape sequences) are written as escapes (`printable`), so the message stays one line of text. Any other
    exception is a bug.
    """

    def __init__(self, message: str):
        super().__init__(printable(message))


#: errno values that say something about the machine or the paths given, never about mwurl's own logic.
ENVIRONMENT = {
    "ENOSPC": "no space left on its disk",
    "EDQUOT": "the disk quota is used up",
    "ENAMETOOLONG": "a name in this path is longer than the system allows (255 bytes)",
    "EROFS": "on a read-only file system",
    "EACCES": "permission denied",
    "EPERM": "operation not permitted",
    "EISDIR": "is a directory",
    "ENOTDIR": "a part of this path is not a folder",
    "ELOOP": "too many levels of symbolic links",
    "EIO": "an input/output error of the disk",
}


def environment_error(e: OSError) -> str | None:
    """The one line for an OSError that is the machine's or the path's (a full disk, a name too long, a folder that
    cannot be written): where, and what; None for any other OSError (a bug keeps its traceback)."""
    import errno

    name = errno.errorcode.get(e.errno or 0, "")
    if name not in ENVIRONMENT:
        return None
    where = e.filename if e.filename is not None else "mwurl"
    return printable(f"{where}: {ENVIRONMENT[name]}")
