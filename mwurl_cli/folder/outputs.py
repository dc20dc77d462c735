"""Where a command may write for a person (`report --out`, `export --out`, a comparison's folder): never over a
file that a results folder checks. A path is followed through its links first, so a link that points into a folder
is refused like the path it points at."""

from __future__ import annotations

import os
from pathlib import Path

from mwurl_cli.config.load import CONFIG_YAML
from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.layout import CHECKPOINTS, MANIFEST
from mwurl_cli.folder.progress import PROGRESS

#: The files at the top of a results folder that its checks (or its writer) read, beside every CSV there.
CHECKED_FILES = (MANIFEST, CONFIG_YAML, ".owner.lock", PROGRESS)
#: The folders of a results folder whose every file is checked (the maze copies) or resumed from (checkpoints).
CHECKED_FOLDERS = ("mazes", CHECKPOINTS)


def results_folder_of(path: Path) -> Path | None:
    """The results folder (a folder holding a manifest) that `path` (already resolved) is, or lies in; None."""
    for candidate in (path, *path.parents):
        if (candidate / MANIFEST).is_file():
            return candidate
    return None


def checked_part(path: Path) -> str | None:
    """What writing at `path`, followed through its links, would do to a results folder it would harm ('would
    replace ..., which the results folder checks'); None where it harms none."""
    real = Path(os.path.realpath(path))
    folder = results_folder_of(real)
    if folder is None:
        return None
    parts = real.relative_to(folder).parts
    if not parts:
        return f"is the results folder {folder} itself"
    if parts[0] in CHECKED_FOLDERS:
        return f"lies in {folder / parts[0]}, which the results folder checks"
    if len(parts) == 1 and (parts[0] in CHECKED_FILES or parts[0].endswith(".csv")):
        return f"would replace {real}, which the results folder checks"
    return None


def refuse_checked(path: Path, what: str) -> None:
    """One MwurlError where writing `what` (a report, an export, a comparison) at `path` would replace a file a
    results folder checks, or write into one of its checked folders or the folder itself."""
    part = checked_part(Path(path))
    if part is not None:
        raise MwurlError(f"{path}: {part}; write the {what} elsewhere (nothing was written)")
