"""`mwurl maze generate`: a family of mazes written as maze files, whole, into a folder of the user's."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from mwurl_cli.config.suite import family_of
from mwurl_cli.errors import MwurlError
from mwurl_cli.files import write_output
from mwurl_cli.model.families import generate


def generate_files(raw: dict[str, Any], out: Path) -> None:
    """Make the family `raw` describes (checked as a config's entry is) and write each maze to out/NAME.txt; a file
    there with other text, or a target that is not a folder, is refused before any is written."""
    family = family_of(raw, "mwurl maze generate")
    made = generate(family, "mwurl maze generate")
    if out.exists() and not out.is_dir():
        raise MwurlError(f"{out}: not a folder; give --out a folder for the maze files (nothing was written)")
    for name, text in made:
        path = out / f"{name}.txt"
        if path.exists() and (not path.is_file() or path.read_bytes() != text.encode("utf-8")):
            raise MwurlError(f"{path}: already there with other text; give another --out (nothing was written)")
    for name, text in made:
        write_output(out / f"{name}.txt", lambda tmp, text=text: tmp.write_text(text, encoding="utf-8"), "maze file")
    typer.echo(f"mazes: {family.describe()}, in {out}: {made[0][0]}.txt ... {made[-1][0]}.txt")
