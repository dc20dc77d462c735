"""What a config asks for: its tasks (maze x method x seed), their models, seeds and evaluation points.

Everything here is decided before anything runs, and is the same for a run, a resume and a check.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from mwurl_cli.config import HORIZON_STATES_MAX, Config
from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.results import CONFIG_YAML
from mwurl_cli.methods import Setting, spec_of
from mwurl_cli.model.gym_import import GymSource, load_gym
from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, TabularMDP, build_mdp
from mwurl_cli.run.sweep import load_study, with_tests


@dataclass(frozen=True)
class Task:
    """One method on one maze with one seed index: the unit of work and of parallelism."""

    method: str
    maze: Path | GymSource
    seed: int
    point: int | None = None  # a sweep's point (see `sweep`); None in a plain run

    @property
    def label(self) -> str:
        where = f"{self.method}/{self.maze.stem}/seed {self.seed}"
        return where if self.point is None else f"point {self.point}/{where}"


def plan_tasks(config: Config) -> list[Task]:
    """Every maze x method x seed of the config, in that order; in a sweep, those of every point, point by point."""
    if config.points:
        return [t for p in config.points for t in _tasks(p.config, p.id)]
    return _tasks(config, None)


def _tasks(config: Config, point: int | None) -> list[Task]:
    return [Task(m, maze, k, point) for maze in config.mazes for m in config.method_names for k in config.seeds]


def config_of(config: Config, task: Task) -> Config:
    """The config a task runs under: its point's in a sweep (the sweep's config, or already the point's)."""
    return config if task.point is None or not config.points else config.points[task.point].config


def keyed(task: Task, columns: tuple[str, ...]) -> tuple[str, ...]:
    """A file's columns for a task's rows: led by `point` in a sweep (see `task_key`)."""
    return columns if task.point is None else ("point", *columns)


def prepare_mdp(config: Config, maze_path: Path | GymSource) -> TabularMDP:
    """Load one maze of the config and build its model, or read a gym: environment's; a config that does not fit
    the maze raises MwurlError. The same file (unchanged) under the same dynamics and rewards gives the same model
    object, built once per process: the thousand tasks of a sweep share it (no method changes its model)."""
    if isinstance(maze_path, GymSource):
        return load_gym(maze_path, f"{config.source}: mazes")
    text = SUPPLIED.get(str(maze_path))
    if text is not None:
        return _built(config.source, Path(maze_path), text, config.dynamics, config.rewards)
    stat = Path(maze_path).stat() if Path(maze_path).is_file() else None
    stamp = (stat.st_mtime_ns, stat.st_size) if stat else None
    return _built(config.source, Path(maze_path), stamp, config.dynamics, config.rewards)


#: Maze texts by path, supplied with the tasks where the files may not be (a Dask worker: see `cluster`); a path
#: here is never read from disk.
SUPPLIED: dict[str, str] = {}


@lru_cache(maxsize=32)
def _built(source: str, maze_path: Path, stamp: tuple | str | None, dynamics: Dynamics, rewards: Rewards) -> TabularMDP:
    """The model of a maze file (`stamp`: its modification time and size) or of its supplied text (a str)."""
    maze = parse_maze(stamp, str(maze_path)) if isinstance(stamp, str) else load_maze(maze_path)
    wind = dynamics.wind
    if wind is not None and len(wind) != maze.width:
        raise MwurlError(f"{source}: dynamics.wind lists {len(wind)} columns but {maze_path} is {maze.width} wide")
    return build_mdp(maze, dynamics, rewards)


def check_config(config: Config) -> list[TabularMDP]:
    """Everything `run` would refuse, without running: mazes parse, fit the config and suit every method (every
    point's, in a sweep)."""
    if config.points:
        found: dict[str, TabularMDP] = {}
        for p in config.points:
            for m in check_config(p.config):
                found.setdefault(m.name, m)
        return list(found.values())
    mdps = [prepare_mdp(config, path) for path in config.mazes]
    setting = setting_of(config)
    for mdp, path in zip(mdps, config.mazes, strict=True):
        if config.max_steps * mdp.n_states > HORIZON_STATES_MAX:
            raise MwurlError(
                f"{config.source}: max_steps {config.max_steps} x {mdp.n_states} states of {path} = "
                f"{config.max_steps * mdp.n_states:.3g} per exact evaluation; at most "
                f"{HORIZON_STATES_MAX:.0e}: lower max_steps"
            )
        for name, params in config.methods:
            spec = spec_of(name)
            if spec.check:
                spec.check(mdp, params, setting, f"{path}: ")
    return mdps


def seed_sequence(config: Config, k: int) -> np.random.SeedSequence:
    """The randomness of seed index k: the same whether k runs alone, among others, in parallel or again."""
    return np.random.SeedSequence([config.seed, k])


def eval_points(config: Config) -> list[int]:
    """Episode counts after which the policy is evaluated: 0, eval_every, 2 eval_every, ..., episodes; or with
    eval_every {log: N}, 0, the end and N points spaced evenly in log(episode) between 1 and the end (rounded, so
    fewer where they meet at the start)."""
    if isinstance(config.eval_every, tuple):
        spread = np.geomspace(1, config.episodes, config.eval_every[1])
        return sorted({0, config.episodes, *(int(round(x)) for x in spread)})
    points = list(range(0, config.episodes, config.eval_every))
    return [*points, config.episodes]


def load_run_config(run_dir: Path, selection: list | None = None) -> Config:
    """The config a results folder was run with, on the copies of its mazes kept in the folder; a sweep's with its
    points, the test points of its `selection` (the manifest's) among them."""
    path = run_dir / CONFIG_YAML
    if not path.is_file():
        raise MwurlError(f"{run_dir}: not a results folder (no {CONFIG_YAML})")
    config = _kept_mazes(load_study(path), run_dir)
    if config.points:
        points = tuple(dataclasses.replace(p, config=_kept_mazes(p.config, run_dir)) for p in config.points)
        config = dataclasses.replace(config, points=points)
        if selection:
            config = with_tests(config, selection)
    return config


def _kept_mazes(config: Config, run_dir: Path) -> Config:
    mazes = tuple(
        run_dir / "mazes" / p.name if isinstance(p, Path) and (run_dir / "mazes" / p.name).is_file() else p
        for p in config.mazes
    )
    return dataclasses.replace(config, mazes=mazes)


def task_key(task: Task) -> tuple:
    """How a task's rows are keyed in every CSV: (method, maze, seed), led by the point in a sweep."""
    key = (task.method, task.maze.stem, task.seed)
    return key if task.point is None else (task.point, *key)


def setting_of(config: Config) -> Setting:
    return Setting(config.gamma, config.max_steps, config.episodes)
