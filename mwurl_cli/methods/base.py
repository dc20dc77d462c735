"""What every method provides to the runner, and what the runner gives every method."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from mwurl_cli.model.arrays import EpisodeLog, Model
from mwurl_cli.model.mdp import TabularMDP

#: Per-episode arrays every method returns from `run_episodes`, in this column order.
EPISODE_FIELDS = ("return", "discounted_return", "steps", "goal")


@dataclass(frozen=True)
class Setting:
    """The experiment around a method: discount, episode length limit, and the number of episodes of the run."""

    gamma: float
    max_steps: int
    episodes: int


class Method:
    """One method on one maze and seed: its parameters, its state arrays and its generator state.

    A method subclasses this and defines `run_episodes` and `policy`; the other hooks have defaults that suit a
    method that writes only episodes.csv and evals.csv. The runner checkpoints a method by pickling its attributes
    (see `checkpoint`), so its whole state must live in them.
    """

    #: Attributes rebuilt from the config when the method is built (a table of all policies, a person's terminal),
    #: left out of a checkpoint and taken from the freshly built method on resume.
    derived: tuple[str, ...] = ()
    #: Write a checkpoint at every sync point (a person's session saves after every rating).
    checkpoint_at_sync: bool = False

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        """Run episodes first .. first+count-1; arrays of length `count` keyed by EPISODE_FIELDS (+ train_return).
        The rows must not depend on how the runner cuts a stretch of episodes into calls."""
        raise NotImplementedError

    def policy(self) -> np.ndarray:
        """The policy to evaluate exactly, shape (S, A), rows summing to 1."""
        raise NotImplementedError

    def behaviour(self, episode: int) -> np.ndarray | None:
        """The stationary policy (S, A) the method acts by in episode `episode` while it learns, when that is not the
        deployed policy (epsilon-greedy around a greedy one); None: it acts by its deployed policy."""
        return None

    def behaviour_estimate(
        self, gamma: float, max_steps: int, episode: int
    ) -> tuple[float, float, float | None] | None:
        """(value, success probability, standard error) of a behaviour that is no stationary policy (policy-experts'
        rounds), from episode `episode` on with the current weights held; the standard error is None when the value
        is exact. None: see `behaviour`."""
        return None

    def drain_logs(self) -> dict[str, list[tuple]]:
        """Rows of the method's own logs (see MethodSpec.logs) made since the last call, by file name; each row
        holds the log's columns in order, and the runner writes it after the columns method, maze, seed."""
        return {}

    def sync_points(self) -> list[int]:
        """Episode counts at which the runner must stop a call, write the rows and maybe checkpoint (a rating)."""
        return []


@dataclass(frozen=True)
class Log:
    """A CSV file a method writes besides episodes.csv and evals.csv: the columns after method, maze, seed, each
    with its kind ("int", "float", "text", or "optional": a number that may be empty), in file order.

    Rows are counted per task and file; a checkpoint records the counts, so a resume keeps exactly the rows the
    method's state has seen. A method therefore drains its rows in the order it makes them."""

    file: str
    columns: tuple[tuple[str, str], ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.columns)

    def named(self, rows: list[tuple]) -> list[dict[str, Any]]:
        """Drained rows with their column names, to be read by name."""
        return [dict(zip(self.names, row, strict=True)) for row in rows]


#: Per episode, a method's own measures by name (weight entropy, share of states with a signal, the return in the
#: reward it learns from): one file that several methods write, so one schema.
DIAGNOSTICS = Log("diagnostics.csv", (("episode", "int"), ("metric", "text"), ("value", "float")))


@dataclass(frozen=True)
class FigureSpec:
    """A figure a method draws from one of its logs, one per maze and method label in `mwurl compare`.

    draw(table, ax, colour, params) gets the rows of that method label on that maze (column arrays, every finished
    seed), the label's colour in every figure and its parameters as the folder's config holds them (plain data),
    and draws on a matplotlib Axes; it imports nothing from matplotlib itself, so a method module stays cheap to
    import. The file is <maze>-<label>-<suffix>.<format>."""

    suffix: str
    log: str
    title: str
    draw: Callable[[dict[str, np.ndarray], Any, str, dict[str, Any]], None]


def never(params: Any) -> bool:
    return False


def no_warnings(params: Any) -> list[tuple[str, str]]:
    return []


@dataclass(frozen=True)
class MethodSpec:
    """A registry entry: what the runner, the config, the results and the figures know of a method.

    Only `name`, `params`, `build`, `summary` and `colour` are required; every other hook has a default that means
    "none".
    """

    name: str
    params: type
    """The parameter dataclass; its fields' `param(...)` docs and checks are the documentation and validation."""
    build: Callable[..., Method]
    """build(mdp, params, setting, seed_sequence, rater=None) -> Method; `rater` is given when `person(params)`."""
    summary: str
    colour: str
    """The method's colour in every figure (its variants share it, each with a line style of its own)."""
    check: Callable[[TabularMDP, Any, Setting, str], None] | None = None
    """Refuse, before anything runs, a maze or setting this method cannot take (raises MwurlError)."""
    logs: tuple[Log, ...] = ()
    figures: tuple[FigureSpec, ...] = ()
    warnings: Callable[[Any], list[tuple[str, str]]] = no_warnings
    """(parameter, message) pairs the config prints as warnings, such as an eta past the theorem's range."""
    refuse: Callable[[Any, Setting], list[tuple[str, str]]] | None = None
    """(key, message) pairs for a setting this method cannot run with, whatever the maze, refused when the config is
    read with the key's place: a key of the method's parameters (eta), else of the config's top level (gamma)."""
    person: Callable[[Any], bool] = never
    """True when a person at the terminal rates this task: the runner then builds it with a rater."""
    rate_with: Callable[[Any, str], Any] | None = None
    """For a method that takes ratings: its params rated by a source (`--feedback human|oracle|replay`)."""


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
    return Model(
        mdp.next_state, mdp.prob, mdp.reward, mdp.terminal, mdp.goal, mdp.start_states, np.cumsum(mdp.start_prob)
    )


def episode_log(count: int, trace: np.ndarray) -> tuple[dict[str, np.ndarray], EpisodeLog]:
    """Fresh per-episode buffers (see `episode_buffers`) and the same arrays, with `trace`, as a kernel's log."""
    out = episode_buffers(count)
    log = EpisodeLog(out["return"], out["discounted_return"], out["steps"], out["goal"], out["train_return"], trace)
    return out, log
