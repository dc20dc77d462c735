"""A config file with what the command line changes in it: --set, --sweep, --maze, --seeds, --episodes, --method,
--feedback; and the record of those changes that a results folder's manifest keeps."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mwurl_cli.config.load import Config, select_methods
from mwurl_cli.config.sweep import load_study, map_points
from mwurl_cli.errors import MwurlError
from mwurl_cli.methods import REGISTRY, spec_of

FEEDBACK = ("human", "oracle", "replay")


@dataclass(frozen=True)
class Changes:
    """What the command line changes in a config (each empty or None where it changes nothing)."""

    sets: tuple[str, ...] = ()
    sweeps: tuple[str, ...] = ()
    mazes: tuple[str, ...] = ()
    seeds: int | None = None
    episodes: int | None = None
    methods: tuple[str, ...] = ()
    feedback: str | None = None

    def record(self) -> dict[str, Any]:
        """The changes as the manifest keeps them (and `mwurl ls` shows them): only those given."""
        out = {
            "set": list(self.sets),
            "sweep": list(self.sweeps),
            "maze": list(self.mazes),
            "seeds": self.seeds,
            "episodes": self.episodes,
            "method": list(self.methods),
            "feedback": self.feedback,
        }
        return {k: v for k, v in out.items() if v not in (None, [], ())}


def load_changed(path: Path, changes: Changes = Changes()) -> Config:
    """The config of `mwurl run CONFIG` with its command-line changes (on every point of a sweep)."""
    options = {
        "mazes": (list(changes.mazes), "--maze") if changes.mazes else None,
        "seeds": (changes.seeds, "--seeds") if changes.seeds is not None else None,
        "episodes": (changes.episodes, "--episodes") if changes.episodes is not None else None,
    }
    cfg = load_study(path, list(changes.sets), options, list(changes.sweeps))
    methods, feedback = list(changes.methods), changes.feedback
    base = select_methods(cfg, methods) if methods else cfg
    if feedback is not None:
        base = with_feedback(base, feedback)
    if not cfg.points:
        return base

    def change(point: Config) -> Config:
        rated = feedback is not None and any(spec_of(n).rate_with for n in point.method_names)
        return with_feedback(point, feedback) if rated else point

    kept = map_points(cfg, change, set(base.method_names) if methods else None)
    return dataclasses.replace(kept, methods=base.methods)


def with_feedback(cfg: Config, source: str) -> Config:
    """The config with every method that takes ratings rated by `source` (--feedback)."""
    if source not in FEEDBACK:
        raise MwurlError(f"--feedback {source}: must be one of {', '.join(FEEDBACK)}")
    rated = [n for n in cfg.method_names if spec_of(n).rate_with]
    if not rated:
        takes = ", ".join(name for name, spec in REGISTRY.items() if spec.rate_with)
        raise MwurlError(f"--feedback {source}: the config has no method that takes ratings ({takes})")
    methods = tuple((n, spec_of(n).rate_with(p, source) if n in rated else p) for n, p in cfg.methods)
    return dataclasses.replace(cfg, methods=methods)
