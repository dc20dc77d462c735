"""Feedback sources for reward-experts: a rating H in [-1, 1] per round, or None to skip the round.

`oracle` is a simulated person who rates the learner's current policy by its exact value on the maze's own reward;
`replay` reads the ratings of a recorded session. A terminal session of a real person plugs in as one more source.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.model.mdp import TabularMDP, evaluate_policy, optimal_values, uniform_policy


class SessionPaused(Exception):
    """The person quit (q) or closed the input (Ctrl-D); the session is saved and can be resumed."""


@dataclass(frozen=True)
class RoundInfo:
    """What a rater sees after a round: its number (of `total`), the episodes so far, the learner's current policy
    (S, A), the round's last episode as rows (state, action, outcome) with its return in the maze's own reward, and
    the strategies' normalized weights. The policy is made only for a rater that asks for it (`policy`)."""

    round: int
    episode: int
    policy_of: Callable[[], np.ndarray]
    total: int = 0
    mdp: TabularMDP | None = None
    trace: np.ndarray | None = None
    episode_return: float = 0.0
    weights: dict[str, float] | None = None

    @property
    def policy(self) -> np.ndarray:
        return self.policy_of()


class FeedbackSource(Protocol):
    def rate(self, info: RoundInfo) -> float | None:
        """H in [-1, 1] for this round, or None to skip it."""
        ...


class Oracle:
    """H = clip(2 (value - lo) / (optimal - lo) - 1 + noise, -1, 1), lo = the uniform random policy's value; exact."""

    def __init__(self, mdp: TabularMDP, gamma: float, horizon: int, noise: float, rng: np.random.Generator):
        self.mdp, self.gamma, self.horizon, self.noise, self.rng = mdp, gamma, horizon, noise, rng
        self.lo = evaluate_policy(mdp, uniform_policy(mdp), gamma, horizon, success=False).value
        self.best = mdp.from_start(optimal_values(mdp, gamma, horizon)[0])

    def rate(self, info: RoundInfo) -> float:
        value = evaluate_policy(self.mdp, info.policy, self.gamma, self.horizon, success=False).value
        h = 0.0 if self.best <= self.lo else 2.0 * (value - self.lo) / (self.best - self.lo) - 1.0
        if self.noise > 0:
            h += self.noise * self.rng.standard_normal()
        return float(np.clip(h, -1.0, 1.0))


class Replay:
    """Ratings from a file: a feedback.csv of an earlier run (its `rating` column, one per round; empty = skipped),
    or plain text with one rating per line (`s` or `skip` for a skipped round)."""

    def __init__(self, path: Path, maze: str, seed: int):
        self.path = path
        self.ratings = read_ratings(path, maze, seed)

    def rate(self, info: RoundInfo) -> float | None:
        if info.round > len(self.ratings):
            raise MwurlError(
                f"{self.path}: holds {len(self.ratings)} ratings, but the run asks for round {info.round}; "
                "record a longer session or run fewer episodes"
            )
        return self.ratings[info.round - 1]


def parse_rating(text: str) -> float | None:
    """A rating typed or stored as text: a number in [-1, 1], or None for a skip (`s`, `skip` or empty)."""
    t = text.strip()
    if t.lower() in ("", "s", "skip"):
        return None
    shown = repr(t) if len(t) <= 24 else repr(t[:20]) + f" (and {len(t) - 20} more characters)"
    try:
        h = float(t.translate(MINUS_SIGNS))
    except ValueError:
        raise ValueError(f"{shown} is not a number") from None
    if not math.isfinite(h) or not -1.0 <= h <= 1.0:
        raise ValueError(f"{shown} is not in [-1, 1]")
    return h


#: Minus signs a keyboard layout or a word processor may type instead of '-': the minus sign, en and em dashes.
MINUS_SIGNS = str.maketrans({"\u2212": "-", "\u2013": "-", "\u2014": "-", "\ufe63": "-", "\uff0d": "-"})


def read_ratings(path: Path, maze: str, seed: int | None) -> list[float | None]:
    """The ratings of one maze and seed, in round order, from a feedback.csv or a plain list.

    With seed None, the shortest list over the file's seeds (a check that every seed has enough)."""
    if not path.is_file():
        raise MwurlError(f"{path}: no such replay file")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as e:
        raise MwurlError(
            f"{path}: not UTF-8 text (byte {e.start}); a replay file is a feedback.csv or one rating per line"
        ) from None
    if lines and "rating" in lines[0].split(","):
        by_seed: dict[str, dict[int, float | None]] = {}
        reader = csv.DictReader(lines)
        for i, row in enumerate(reader, start=2):
            if ("maze" in row and row["maze"] != maze) or (
                seed is not None and "seed" in row and str(row["seed"]) != str(seed)
            ):
                continue
            try:
                by_seed.setdefault(str(row.get("seed")), {}).setdefault(
                    int(row["round"]), parse_rating(row["rating"] or "")
                )
            except (ValueError, TypeError, KeyError) as e:
                raise MwurlError(f"{path}:{i}: bad rating row ({e})") from None
        lists = [[r[k] for k in sorted(r)] for r in by_seed.values()]
        return min(lists, key=len) if lists else []
    out = []
    for i, line in enumerate(lines, start=1):
        try:
            out.append(parse_rating(line))
        except ValueError as e:
            raise MwurlError(f"{path}:{i}: {e}; a rating is a number in [-1, 1] or s to skip") from None
    return out
