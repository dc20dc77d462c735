"""What a config asks for, resolved once per command: its tasks (maze x method x seed, point by point in a sweep),
their order and keys, their configs, episodes and evaluation points, and the models of its mazes.

Everything here is decided before anything runs, and is the same for a run, a resume, a check and a comparison: the
runner executes a `Plan`, the writer orders its files by it, the folder's checks account for its rows by it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from mwurl_cli.config.load import CONFIG_YAML, HORIZON_STATES_MAX, Config
from mwurl_cli.config.sweep import load_study, test_stage, with_tests
from mwurl_cli.errors import MwurlError
from mwurl_cli.methods import Setting, spec_of
from mwurl_cli.model.gym_import import GymSource, load_gym
from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, TabularMDP, build_mdp
from mwurl_cli.signals import check as check_signals


@dataclass(frozen=True, slots=True)
class Task:
    """One method on one maze with one seed index: the unit of work and of parallelism. Slotted, its label and key
    made once: a study of 100,000 tasks holds 100,000 of them (about 250 bytes each)."""

    method: str
    maze: Path | GymSource
    seed: int
    point: int | None = None  # a sweep's point (see `config.sweep`); None in a plain run
    #: How messages, the journal and checkpoints name the task: method/maze/seed k (led by its point).
    label: str = field(init=False, repr=False, compare=False)
    #: How the task's rows are keyed in every CSV: (method, maze, seed), led by the point in a sweep.
    key: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        stem = _stem(self.maze)
        where = f"{self.method}/{stem}/seed {self.seed}"
        object.__setattr__(self, "label", where if self.point is None else f"point {self.point}/{where}")
        key = (self.method, stem, self.seed)
        object.__setattr__(self, "key", key if self.point is None else (self.point, *key))

    def keyed(self, columns: tuple[str, ...]) -> tuple[str, ...]:
        """A file's columns for this task's rows: led by `point` in a sweep."""
        return columns if self.point is None else ("point", *columns)


@lru_cache(maxsize=1024)
def _stem(maze: Path | GymSource) -> str:
    """A maze's name, one str shared by all its tasks."""
    return maze.stem


@dataclass(frozen=True, eq=False)
class Plan:
    """A config's tasks in plan order (maze, method, seed; point by point in a sweep), made once by `make_plan`."""

    config: Config
    tasks: tuple[Task, ...]
    _points: dict[int | None, list[int]] = field(default_factory=dict, repr=False)

    @cached_property
    def rank(self) -> dict[Task, int]:
        return {t: i for i, t in enumerate(self.tasks)}

    @cached_property
    def by_label(self) -> dict[str, Task]:
        return {t.label: t for t in self.tasks}

    @cached_property
    def by_key(self) -> dict[tuple, Task]:
        return {t.key: t for t in self.tasks}

    @property
    def prefix(self) -> tuple[str, ...]:
        """The columns leading every file of the folder: ("point",) in a sweep."""
        return ("point",) if self.config.points else ()

    def config_of(self, task: Task) -> Config:
        """The config a task runs under: its point's in a sweep."""
        return config_of(self.config, task)

    def episodes(self, task: Task) -> int:
        return self.config_of(task).episodes

    def eval_points(self, task: Task) -> list[int]:
        """The task's evaluation points (computed once per sweep point)."""
        if task.point not in self._points:
            self._points[task.point] = eval_points(self.config_of(task))
        return self._points[task.point]

    def rated(self) -> bool:
        """Whether a person rates some task of the plan at the terminal (a session: its tasks run here, in turn)."""
        return any(spec_of(t.method).person(self.config_of(t).params_of(t.method)) for t in self.tasks)

    def with_selection(self, chosen: list[dict]) -> Plan:
        """The plan with a sweep's test points (each selected method's best point on the test seeds) after its tasks."""
        return make_plan(with_tests(self.config, chosen))

    def work(self, tasks: list[Task] | None = None) -> tuple[int, int]:
        """(tasks, episodes) that running `tasks` (default: all) will do, with the test runs a sweep's selection will
        add when it has not selected yet."""
        tasks = list(self.tasks) if tasks is None else tasks
        episodes = sum(self.episodes(t) for t in tasks)
        select = (self.config.sweep or {}).get("select")
        if not select or any(p.phase == "test" for p in self.config.points):
            return len(tasks), episodes
        extra_tasks, extra_episodes = test_stage(self.config)
        return len(tasks) + extra_tasks, episodes + extra_episodes


def make_plan(config: Config) -> Plan:
    """Every maze x method x seed of the config, in that order; in a sweep, those of every point, point by point.
    The number of tasks was bounded when the config was read (see `config.load.TASKS_MAX`)."""
    if not config.points:
        return Plan(config, tuple(_tasks(config, None)))
    tasks: list[Task] = []
    for p in config.points:
        check_signals()  # a sweep of many points: a Ctrl-C stops here
        tasks += _tasks(p.config, p.id)
    return Plan(config, tuple(tasks))


def _tasks(config: Config, point: int | None) -> list[Task]:
    return [Task(m, maze, k, point) for maze in config.mazes for m in config.method_names for k in config.seeds]


def config_of(config: Config, task: Task) -> Config:
    """The config a task runs under: its point's in a sweep (the sweep's config, or already the point's)."""
    return config if task.point is None or not config.points else config.points[task.point].config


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


#: Maze texts by path, supplied with the tasks where the files may not be (a Dask worker: see `run.cluster`); a path
#: here is never read from disk.
SUPPLIED: dict[str, str] = {}


@lru_cache(maxsize=32)
def _built(source: str, maze_path: Path, stamp: tuple | str | None, dynamics: Dynamics, rewards: Rewards) -> TabularMDP:
    """The model of a maze file (`stamp`: its modification time and size) or of its supplied text (a str)."""
    maze = parse_maze(stamp, str(maze_path)) if isinstance(stamp, str) else load_maze(maze_path)
    wind = dynamics.wind
    if wind is not None and len(wind) != maze.width:
        raise MwurlError(f"{source}: dynamics.wind lists {len(wind)} columns but {maze_path} is {maze.width} wide")
    if dynamics.stochastic_wind and wind is None:
        raise MwurlError(f"{source}: dynamics.stochastic_wind varies the wind, but dynamics.wind gives none")
    return build_mdp(maze, dynamics, rewards)


def check_config(config: Config) -> list[TabularMDP]:
    """Everything `run` would refuse, without running: mazes parse, fit the config and suit every method (every
    point's, in a sweep)."""
    if config.points:
        found: dict[str, TabularMDP] = {}
        for p in config.points:
            check_signals()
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
        if config.suite:
            _check_scorable(config, mdp, path)
    return mdps


def _check_scorable(config: Config, mdp: TabularMDP, path: Path | GymSource) -> None:
    """A suite's maze must have a normalized score: its optimum above the uniform random policy's value."""
    from mwurl_cli.model.mdp import at_start, evaluate_policy, optimal_values, uniform_policy

    optimal = at_start(optimal_values(mdp, config.gamma, config.max_steps)[0], mdp.start_states, mdp.start_prob)
    uniform = evaluate_policy(mdp, uniform_policy(mdp), config.gamma, config.max_steps, success=False).value
    check_scorable(f"{config.source}: mazes: {path.stem}", optimal, uniform)


#: A maze whose optimum is within this (relative) of the uniform policy's value has no normalized score.
FLAT = 1e-12


def check_scorable(where: str, optimal: float, uniform: float) -> None:
    """Refuse, in one line, a maze on which no score can be normalized: its optimum equals the uniform random
    policy's value."""
    if abs(optimal - uniform) <= FLAT * max(1.0, abs(optimal)):
        raise MwurlError(
            f"{where}: the optimal value {optimal:.6g} equals the uniform random policy's, so no score can be "
            "normalized on it; leave it out of the suite"
        )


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
    config = _kept_mazes(load_study(path, strict_claims=False), run_dir)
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


def setting_of(config: Config) -> Setting:
    return Setting(config.gamma, config.max_steps, config.episodes)
