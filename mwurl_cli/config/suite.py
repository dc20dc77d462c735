"""A config's many mazes: a folder or a glob of maze files (`mazes: [suite/*.txt]`), and generated families
(`mazes: [{family: perfect, size: 11x11, count: 50, seed: 0}]`, see `model.families`). A config with either is a
suite: `mwurl compare` aggregates it across its mazes (`analysis.suite`).

A family's mazes are written as ordinary maze files to mwurl's cache (one folder per family and parameters: the same
entry gives the same files, which the run then copies into the results folder's mazes/ and hashes like any other);
config.yaml keeps the entry as written, and a resumed folder runs on its own copies.
"""

from __future__ import annotations

import glob
import hashlib
import json
from pathlib import Path
from typing import Any

from mwurl_cli.errors import MwurlError
from mwurl_cli.model.families import Family, generate

#: The keys of a family entry, with what each takes (the defaults are Family's).
FAMILY_KEYS = {
    "family": "perfect, rooms or open",
    "size": "WIDTHxHEIGHT, such as 11x11",
    "count": "how many mazes, 1 to 10,000",
    "seed": "a whole number from 0",
    "extra": "perfect and rooms: the fraction of remaining walls (doorways) opened, 0 to 1",
    "rooms": "rooms: k, for k x k rooms",
    "holes": "open: the chance of a hole in each cell, 0 to 1",
    "start": "corner or random",
    "goal": "corner, far or random",
}
COUNT_MAX = 10_000
#: A family's cells in all (count x width x height): they are made in Python, about 7 s a million (0.7 s for ten
#: 101x101 perfect mazes), so at most about 15 s.
CELLS_MAX = 2_000_000
#: Changes whenever a family's mazes change for the same entry (the cache is kept per version of the makers).
MAKERS_VERSION = 1


def is_many(text: str) -> bool:
    """Whether a mazes entry names many files: a glob or a folder."""
    return any(ch in text for ch in "*?[") or Path(text).is_dir()


def expand(text: str, base_dir: Path, where: str) -> list[Path]:
    """The maze files of a glob or a folder (its *.txt), in name order, found as maze files are (the working
    directory first, then the config's folder and the one above it)."""
    for root in [Path()] if Path(text).is_absolute() else [Path(), base_dir, base_dir.parent]:
        pattern = str(root / text)
        pattern = str(Path(pattern) / "*.txt") if Path(pattern).is_dir() else pattern
        found = sorted(Path(p).resolve() for p in glob.glob(pattern) if Path(p).is_file())
        if found:
            return found
    if any(Path(root, text).is_dir() for root in (Path(), base_dir, base_dir.parent)):
        raise MwurlError(f"{where}: folder {text!r} holds no maze file (*.txt)")
    raise MwurlError(f"{where}: {text!r} matches no maze file")


def family_of(raw: dict[str, Any], where: str) -> Family:
    """A family entry checked (each bad key or value one line naming it) as a Family."""
    for key in raw:
        if key not in FAMILY_KEYS:
            known = "; ".join(f"{k}: {v}" for k, v in FAMILY_KEYS.items())
            raise MwurlError(f"{where}: unknown key {key!r} in a maze family ({known})")
    if "family" not in raw or "size" not in raw:
        raise MwurlError(f"{where}: a maze family needs family and size ({{family: perfect, size: 11x11, count: 50}})")
    width, height = _size(raw["size"], where)
    values: dict[str, Any] = {"family": _text(raw, "family", where), "width": width, "height": height}
    for key, low, high in (("count", 1, COUNT_MAX), ("seed", 0, 2**63 - 1), ("rooms", 1, 1000)):
        if key in raw:
            values[key] = _whole(raw[key], low, high, f"{where}: {key}")
    if values.get("count", 1) * width * height > CELLS_MAX:
        raise MwurlError(
            f"{where}: {values.get('count', 1):,} mazes of {width}x{height} are "
            f"{values.get('count', 1) * width * height:,} cells; a family makes at most {CELLS_MAX:,} in all"
        )
    for key in ("extra", "holes"):
        if key in raw:
            values[key] = _fraction(raw[key], f"{where}: {key}")
    for key in ("start", "goal"):
        if key in raw:
            values[key] = _text(raw, key, where)
    return Family(**values)


def generated(family: Family, where: str) -> list[Path]:
    """The family's maze files, made (in the cache, see the module) where they are not there yet."""
    made = generate(family, where)
    folder = _cache() / _digest(family)
    paths = [folder / f"{name}.txt" for name, _ in made]
    if all(p.is_file() and p.read_text(encoding="utf-8") == text for p, (_, text) in zip(paths, made, strict=True)):
        return paths
    from mwurl_cli.files import write_atomic

    try:
        folder.mkdir(parents=True, exist_ok=True)
        for path, (_, text) in zip(paths, made, strict=True):
            write_atomic(path, text)
    except OSError as e:
        raise MwurlError(f"{folder}: cannot write the generated mazes there ({e.strerror or e})") from None
    return paths


def written(family: Family) -> dict[str, Any]:
    """A family entry as config.yaml records it: every key, defaults filled in."""
    entry = {"family": family.family, "size": f"{family.width}x{family.height}", "count": family.count}
    entry |= {"seed": family.seed, "extra": family.extra, "start": family.start, "goal": family.goal}
    if family.family == "rooms":
        entry["rooms"] = family.rooms
    if family.family == "open":
        entry["holes"] = family.holes
    return entry


def described(entries: tuple[Any, ...]) -> str:
    """What a suite's mazes are: `52 mazes: 50 generated (perfect 11x11 from seed 0), 2 files`."""
    families = [family_of(e, "mazes") for e in entries if isinstance(e, dict)]
    files = sum(isinstance(e, str) and not e.startswith("gym:") for e in entries)
    gyms = sum(isinstance(e, str) and e.startswith("gym:") for e in entries)
    total = sum(f.count for f in families) + files + gyms
    parts = [f"{sum(f.count for f in families)} generated ({'; '.join(f.describe() for f in families)})"] * bool(
        families
    )
    parts += [f"{files} file{'s' * (files != 1)}"] * bool(files) + [f"{gyms} gym: environments"] * bool(gyms)
    return f"{total} mazes: {', '.join(parts)}"


def _cache() -> Path:
    from mwurl_cli.model.jit import user_cache

    return user_cache() / "mazes"


def _digest(family: Family) -> str:
    key = json.dumps([MAKERS_VERSION, written(family), family.rooms, family.holes], sort_keys=True)
    return f"{family.family}-{hashlib.sha256(key.encode()).hexdigest()[:16]}"


def _size(value: Any, where: str) -> tuple[int, int]:
    parts = str(value).lower().split("x")
    if len(parts) == 2 and all(p.strip().isdigit() for p in parts):
        return int(parts[0]), int(parts[1])
    raise MwurlError(f"{where}: size {value!r} is not WIDTHxHEIGHT (such as 11x11)")


def _text(raw: dict[str, Any], key: str, where: str) -> str:
    if not isinstance(raw[key], str):
        raise MwurlError(f"{where}: {key} must be text ({FAMILY_KEYS[key]}), not {raw[key]!r}")
    return raw[key]


def _whole(value: Any, low: int, high: int, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise MwurlError(f"{where}: {value!r} is not a whole number from {low:,} to {high:,}")
    return value


def _fraction(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        raise MwurlError(f"{where}: {value!r} is not a number from 0 to 1")
    return float(value)
