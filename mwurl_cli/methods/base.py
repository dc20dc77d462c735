"""What every method provides to the runner, and what the runner gives every method."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from mwurl_cli.kernels import EpisodeLog, Model
from mwurl_cli.mdp import TabularMDP

#: Per-episode arrays every method returns from `run_episodes`, in this column order.
EPISODE_FIELDS = ("return", "discounted_return", "steps", "goal")


@dataclass(frozen=True)
class Setting:
    """The experiment around a method: discount, episode length limit, and the number of episodes of the run."""

    gamma: float
    max_steps: int
    episodes: int


class Method(Protocol):
    """One method on one maze and seed; it holds its parameters, its state arrays and its generator state."""

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        """Run episodes first .. first+count-1; arrays of length `count` keyed by EPISODE_FIELDS (+ extras)."""
        ...

    def policy(self) -> np.ndarray:
        """The policy to evaluate exactly, shape (S, A), rows summing to 1."""
        ...


#: A method may also define ``drain_logs() -> {file name: (columns, rows)}``: its extra rows since the last call,
#: written by the runner to that file of the results folder behind the columns method, maze, seed.


@dataclass(frozen=True)
class MethodSpec:
    """A registry entry: the CLI name, the parameter dataclass (its field docs are the documentation), a builder."""

    name: str
    params: type
    build: Callable[[TabularMDP, Any, Setting, np.random.SeedSequence], Method]
    summary: str
    check: Callable[[TabularMDP, Any, Setting, str], None] | None = None
    """Refuse, before anything runs, a maze or setting this method cannot take (raises MwurlError)."""


def episode_buffers(count: int) -> dict[str, np.ndarray]:
    """Empty per-episode output arrays for a kernel to fill (train_return: the return in the reward it learns from)."""
    return {
        "return": np.zeros(count),
        "discounted_return": np.zeros(count),
        "steps": np.zeros(count, dtype=np.int64),
        "goal": np.zeros(count, dtype=np.int8),
        "train_return": np.zeros(count),
    }


def model_of(mdp: TabularMDP) -> Model:
    """The model as a kernel takes it."""
    return Model(mdp.next_state, mdp.prob, mdp.reward, mdp.terminal, mdp.goal, mdp.start)


def episode_log(count: int, trace: np.ndarray) -> tuple[dict[str, np.ndarray], EpisodeLog]:
    """Fresh per-episode buffers (see `episode_buffers`) and the same arrays, with `trace`, as a kernel's log."""
    out = episode_buffers(count)
    log = EpisodeLog(out["return"], out["discounted_return"], out["steps"], out["goal"], out["train_return"], trace)
    return out, log
