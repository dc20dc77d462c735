"""What a process that draws figures runs (see face.drawing.draw_jobs): its warm-up and its jobs. It imports the
figures (and matplotlib) only when it runs, so that the main process hands these functions to the workers without
loading matplotlib itself."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from mwurl_cli.figures.jobs import Job


def ready_to_draw(palette: dict[str, str], emit: Callable[[Any], None]) -> None:
    """A drawing process's warm-up: the figures loaded (with matplotlib), the methods' colours installed."""
    from mwurl_cli.figures.style import use_palette

    use_palette(palette)
    emit(None)


def drawn(item: tuple[Job, Path, str], emit: Callable[[Any], None]) -> None:
    """A drawing process's job: one figure drawn (`draw_one`), its file sent back."""
    emit(draw_one(item))


def draw_one(item: tuple[Job, Path, str]) -> Path:
    """Draw one job's figure into a folder in a format (figures.draw.draw_job); returns the file."""
    from mwurl_cli.figures.draw import draw_job

    return draw_job(*item)
