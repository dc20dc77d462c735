"""`gym:` entries of a config's mazes: a Gymnasium environment's exact model, read from ``env.unwrapped.P``.

Gymnasium's ``P[s][a]`` lists (probability, next state, reward, terminated) per outcome. It is not part of its
official API, and what it holds needs care (measured in Gymnasium 1.4.0): equal outcomes are listed separately
(FrozenLake, slippery CliffWalking, rainy Taxi), what follows a terminated transition is not absorbing (the goal of
CliffWalking and the delivered states of Taxi keep moving), CliffWalking's cliff cells are states no one occupies and
Taxi starts from a distribution over 300 states. So the model read here

- merges outcomes with the same (next state, reward, terminated), adding their probabilities in listed order;
- sends every terminated outcome to an absorbing end state (reward 0 ever after): the *goal* end for the outcomes
  with the largest reward any terminated outcome has (FrozenLake's goal, against its holes' 0; CliffWalking's and
  Taxi's only kind), a second, failed end for the others, so that "success" is reaching the goal end;
- keeps only the states reachable from the start distribution (in Gymnasium's order, the ends last);
- keeps the start distribution (``initial_state_distrib``), and checks what it reads: Discrete spaces, a P entry
  for every state and action, probabilities >= 0 summing to 1, next states in range, finite rewards.

An outcome that leaves the state unchanged without ending the episode counts as a bump (the `bump` strategy).
FrozenLake, CliffWalking and mwurl's own exported mazes are grids: their map is kept for the policy figure.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections import deque
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mwurl_cli.errors import MwurlError
from mwurl_cli.model.maze import ACTIONS, Maze
from mwurl_cli.model.mdp import EVENT_BUMP, EVENT_GOAL, EVENT_HOLE, EVENT_NONE, REWARD_MAX, TabularMDP
from mwurl_cli.params import load_yaml

PREFIX = "gym:"
#: Action names of the environments whose actions are known; any other has a0, a1, ...
KNOWN_ACTIONS = {
    "FrozenLakeEnv": ("left", "down", "right", "up"),
    "CliffWalkingEnv": ("up", "right", "down", "left"),
    "TaxiEnv": ("south", "north", "east", "west", "pickup", "dropoff"),
    "MazeEnv": ACTIONS,
}
TOLERANCE = 1e-9  # how far a state-action's probabilities may sum from 1


@dataclass(frozen=True)
class GymSource:
    """One `gym:ID?key=value&...` entry: the environment id and its make kwargs (YAML scalars)."""

    text: str
    id: str
    kwargs: tuple[tuple[str, Any], ...] = ()

    @property
    def stem(self) -> str:
        """Its name in results (rows, file names): the id and kwargs with / and other separators as '-'."""
        raw = self.id + "".join(f"_{k}={_shown(v)}" for k, v in self.kwargs)
        return "".join(ch if ch.isalnum() or ch in "-_=.+" else "-" for ch in raw)

    def __str__(self) -> str:
        return self.text


def _shown(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def is_gym(text: str) -> bool:
    return isinstance(text, str) and text.startswith(PREFIX)


def parse_source(text: str, at: str) -> GymSource:
    """Parse `gym:ID?key=value&...`; a malformed entry raises MwurlError naming `at`."""
    body = text[len(PREFIX) :].strip()
    env_id, _, query = body.partition("?")
    if not env_id or any(ch.isspace() for ch in env_id):
        raise MwurlError(f"{at}: {text!r} names no environment; write gym:ID such as gym:FrozenLake-v1")
    kwargs = []
    for part in query.split("&") if query else []:
        key, eq, value = part.partition("=")
        if not eq or not key.isidentifier():
            raise MwurlError(f"{at}: {text!r}: {part!r} is not key=value (gym:FrozenLake-v1?map_name=8x8)")
        if key in dict(kwargs):
            raise MwurlError(f"{at}: {text!r} sets {key} twice")
        try:
            parsed = load_yaml(value) if value else None
            kwargs.append((key, tuple(parsed) if isinstance(parsed, list) else parsed))
        except yaml.YAMLError:
            raise MwurlError(f"{at}: {text!r}: {key}={value} is not a YAML scalar") from None
    return GymSource(text, env_id, tuple(kwargs))


def _gymnasium():
    try:
        import gymnasium
    except ImportError:
        raise MwurlError(
            "gym: entries need Gymnasium, an optional extra: pip install 'mwurl[gym]' (or pip install gymnasium)"
        ) from None
    register(gymnasium)
    return gymnasium


#: mwurl's mazes as an environment (mwurl_cli.gym), registered by this id wherever Gymnasium is used from mwurl.
MAZE_ENV_ID, MAZE_ENV_STEPS = "mwurl/Maze-v0", 200


def register(gymnasium: Any) -> None:
    """Register mwurl/Maze-v0 unless something already did (the class is imported only when it is made)."""
    if MAZE_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=MAZE_ENV_ID, entry_point="mwurl_cli.gym:MazeEnv", max_episode_steps=MAZE_ENV_STEPS)


def gymnasium_version() -> str:
    return _gymnasium().__version__


def spec_of(source: GymSource, at: str) -> Any:
    """The registered EnvSpec of the id; an unknown id, or one of which the installed Gymnasium has only another
    version, raises MwurlError saying which id to use."""
    gym = _gymnasium()
    try:
        return gym.spec(source.id)
    except gym.error.Error:
        ns, name, _ = gym.envs.registration.parse_env_id(source.id) if _parses(gym, source.id) else (None, None, None)
        versions = sorted(
            (s.version, s.id)
            for s in gym.envs.registry.values()
            if s.name == name and s.namespace == ns and s.version is not None
        )
        if versions:
            raise MwurlError(
                f"{at}: Gymnasium {gym.__version__} has no {source.id}; use gym:{versions[-1][1]} "
                f"(versions here: {', '.join(v for _, v in versions)})"
            ) from None
        raise MwurlError(f"{at}: Gymnasium {gym.__version__} has no environment {source.id!r}") from None


def _parses(gym: Any, env_id: str) -> bool:
    try:
        gym.envs.registration.parse_env_id(env_id)
    except gym.error.Error:
        return False
    return True


def check_kwargs(source: GymSource, at: str) -> None:
    """Refuse make kwargs the environment does not take, of a type its signature does not state (a bool parameter
    takes true or false only: Gymnasium would read the text `maybe` as true), and `render_mode` (mwurl reads a model,
    it never watches one)."""
    import inspect

    spec = spec_of(source, at)
    if not isinstance(spec.entry_point, str):
        return
    try:
        creator = _gymnasium().envs.registration.load_env_creator(spec.entry_point)
        parameters = inspect.signature(creator).parameters
    except (ImportError, AttributeError, ValueError, TypeError):  # a creator mwurl cannot inspect: Gymnasium decides
        return
    where = source.text if at in ("", source.text) else f"{at}: {source.text}"
    named = {k: p for k, p in parameters.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    free = any(p.kind is p.VAR_KEYWORD for p in parameters.values())
    for key, value in source.kwargs:
        if key == "render_mode":
            raise MwurlError(
                f"{at}: {source.text!r}: render_mode is for watching an environment; mwurl reads its model"
            )
        if key not in named:
            if free:
                continue
            valid = ", ".join(k for k in named if k not in ("self", "render_mode"))
            raise MwurlError(f"{where}: {source.id} takes no keyword {key!r} (it takes: {valid})")
        expected = _kind_of(named[key])
        if expected is not None and not _is_kind(value, expected):
            raise MwurlError(
                f"{where}: {key}={_shown(value)} is not of type {expected.__name__} ({key} of {source.id} is "
                f"{_describe(named[key])})"
            )


def _kind_of(parameter: Any) -> type | None:
    """The scalar type a make kwarg must have: its annotation's, else its default's (None where neither says)."""
    annotation = parameter.annotation
    if isinstance(annotation, str):  # postponed annotations: the text names the type
        text = annotation.replace(" ", "")
        for kind in (bool, int, float, str):
            if text in (kind.__name__, f"{kind.__name__}|None", f"None|{kind.__name__}"):
                return kind
        return None
    for kind in (bool, int, float, str):
        if annotation is kind:
            return kind
    default = parameter.default
    return type(default) if isinstance(default, bool | int | float | str) else None


def _is_kind(value: Any, kind: type) -> bool:
    if value is None:
        return True  # Gymnasium's own default handling
    if kind is bool:
        return isinstance(value, bool)
    if kind is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    return isinstance(value, kind) and not (kind is int and isinstance(value, bool))


def _describe(parameter: Any) -> str:
    annotation = parameter.annotation
    shown = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    return f"{shown} (default {parameter.default!r})" if parameter.default is not parameter.empty else str(shown)


def time_limit(source: GymSource, at: str) -> int | None:
    """The environment's registered time limit (max_episode_steps), or None."""
    return spec_of(source, at).max_episode_steps


@lru_cache(maxsize=8)
def load_gym(source: GymSource, at: str = "") -> TabularMDP:
    """The exact model of the environment (see the module); anything it cannot use raises MwurlError naming `at`."""
    gym = _gymnasium()
    where = f"{at}: {source.text}" if at else source.text
    check_kwargs(source, at or source.text)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kwargs = {k: list(v) if isinstance(v, tuple) else v for k, v in source.kwargs}
            env = gym.make(source.id, disable_env_checker=True, **kwargs).unwrapped
    except Exception as e:  # a make kwarg the environment does not take, a missing file, ...
        raise MwurlError(f"{where}: gymnasium.make failed: {type(e).__name__}: {e}") from None
    n_s, n_a = _discrete(env.observation_space, where, "observation"), _discrete(env.action_space, where, "action")
    table = getattr(env, "P", None)
    if table is None:
        raise MwurlError(
            f"{where}: {type(env).__name__} has no transition table P; mwurl needs a known model "
            "(Gymnasium's toy-text environments have one)"
        )
    start = np.asarray(getattr(env, "initial_state_distrib", np.zeros(0)), dtype=float)
    if start.shape != (n_s,) or (start < 0).any() or abs(start.sum() - 1.0) > TOLERANCE:
        raise MwurlError(f"{where}: no start distribution over its {n_s} states (initial_state_distrib)")
    merged = [[_outcomes(table, s, a, n_s, where) for a in range(n_a)] for s in range(n_s)]
    return _model(env, source, merged, start)


def _discrete(space: Any, where: str, what: str) -> int:
    if type(space).__name__ != "Discrete" or int(getattr(space, "start", 0)) != 0:
        raise MwurlError(f"{where}: its {what} space is {space}, not Discrete(n); mwurl models tabular environments")
    return int(space.n)


def _outcomes(table: Any, s: int, a: int, n_s: int, where: str) -> list[tuple[float, int, float, bool]]:
    """P[s][a] with equal (next state, reward, terminated) merged, validated."""
    try:
        listed = list(table[s][a])
    except (KeyError, IndexError, TypeError):
        raise MwurlError(f"{where}: P has no entry for state {s}, action {a}") from None
    merged: dict[tuple[int, float, bool], float] = {}
    for item in listed:
        try:
            p, nxt, r, term = float(item[0]), int(item[1]), float(item[2]), bool(item[3])
        except (TypeError, ValueError, IndexError):
            raise MwurlError(
                f"{where}: P[{s}][{a}] holds {item!r}, not (probability, state, reward, terminated)"
            ) from None
        if not (0.0 <= p <= 1.0) or not 0 <= nxt < n_s or not math.isfinite(r) or abs(r) > REWARD_MAX:
            raise MwurlError(f"{where}: P[{s}][{a}] holds {item!r}: a probability, state or reward out of range")
        if p > 0.0:
            key = (nxt, r, term)
            merged[key] = merged.get(key, 0.0) + p
    total = sum(merged.values())
    if abs(total - 1.0) > TOLERANCE:
        raise MwurlError(f"{where}: the probabilities of P[{s}][{a}] sum to {total!r}, not 1")
    return [(p, nxt, r, term) for (nxt, r, term), p in merged.items()]


def _model(env: Any, source: GymSource, merged: list, start: np.ndarray) -> TabularMDP:
    n_a = len(merged[0])
    ended = [r for row in merged for out in row for _, _, r, term in out if term]
    best = max(ended) if ended else None
    kept = _reachable(merged, np.flatnonzero(start > 0))
    index = {s: i for i, s in enumerate(kept)}
    failed = any(term and r != best for row in merged for out in row for _, _, r, term in out)
    goal_end, fail_end = len(kept), len(kept) + 1
    n = len(kept) + (1 if best is not None else 0) + (1 if failed else 0)
    k = max(len(out) for s in kept for out in merged[s])
    next_state = np.repeat(np.arange(n, dtype=np.int64)[:, None, None], n_a * k, axis=1).reshape(n, n_a, k)
    prob, reward, event = np.zeros((n, n_a, k)), np.zeros((n, n_a, k)), np.zeros((n, n_a, k), dtype=np.int8)
    for i, s in enumerate(kept):
        for a, out in enumerate(merged[s]):
            for j, (p, nxt, r, term) in enumerate(out):
                end = goal_end if term and r == best else fail_end
                next_state[i, a, j] = end if term else index[nxt]
                prob[i, a, j], reward[i, a, j] = p, r
                event[i, a, j] = (EVENT_GOAL if end == goal_end else EVENT_HOLE) if term else _bump(s, nxt)
    prob[len(kept) :, :, 0] = 1.0
    terminal = np.arange(n) >= len(kept)
    goal = np.arange(n) == goal_end
    starts = np.array([index[s] for s in np.flatnonzero(start > 0)], dtype=np.int64)
    maze, cells, state_of_cell = _grid(env, kept, n)
    labels = tuple(
        [_label(env, s, cells[i]) for i, s in enumerate(kept)] + ["end (goal)", "end (failed)"][: n - len(kept)]
    )
    name = type(env).__name__
    actions = KNOWN_ACTIONS.get(name, tuple(f"a{i}" for i in range(n_a)))
    if len(actions) != n_a:
        actions = tuple(f"a{i}" for i in range(n_a))
    return TabularMDP(
        maze=maze,
        next_state=next_state,
        prob=prob,
        reward=reward,
        event=event,
        terminal=terminal,
        goal=goal,
        start_states=starts,
        start_prob=start[start > 0],
        cells=cells,
        state_of_cell=state_of_cell,
        name=source.stem,
        actions=actions,
        labels=labels,
        source={"gym": source.id, "kwargs": dict(source.kwargs), "gymnasium": gymnasium_version()},
    )


def _bump(s: int, nxt: int) -> int:
    return EVENT_BUMP if nxt == s else EVENT_NONE


def _reachable(merged: list, starts: np.ndarray) -> list[int]:
    """The states reachable from `starts` by outcomes that do not end the episode, in increasing order."""
    seen = set(int(s) for s in starts)
    queue = deque(seen)
    while queue:
        s = queue.popleft()
        for out in merged[s]:
            for _, nxt, _, term in out:
                if not term and nxt not in seen:
                    seen.add(nxt)
                    queue.append(nxt)
    return sorted(seen)


def _grid(env: Any, kept: list[int], n: int) -> tuple[Maze | None, np.ndarray, np.ndarray | None]:
    """The map of a grid environment (FrozenLake, CliffWalking, mwurl's own) with each kept state's cell."""
    rows = _map_rows(env)
    cells = np.full((n, 2), -1, dtype=np.int64)
    if rows is None:
        return None, cells, None
    width = len(rows[0])
    state_of_cell = np.full((len(rows), width), -1, dtype=np.int64)
    for i, s in enumerate(kept):
        cells[i] = _cell_of(env, s, width)
        state_of_cell[tuple(cells[i])] = i
    start = next((r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == "S")
    return Maze(type(env).__name__, tuple(rows), start), cells, state_of_cell


def _map_rows(env: Any) -> list[str] | None:
    name = type(env).__name__
    if name == "FrozenLakeEnv":
        return ["".join(ch.decode() for ch in row).replace("F", ".") for row in env.desc]
    if name == "CliffWalkingEnv":
        h, w = env.shape
        rows = [["."] * w for _ in range(h)]
        for r, c in zip(*np.nonzero(env._cliff), strict=True):
            rows[r][c] = "C"
        rows[h - 1][0], rows[h - 1][w - 1] = "S", "G"
        return ["".join(row) for row in rows]
    if name == "MazeEnv":
        return list(env.maze.rows)
    return None


def _cell_of(env: Any, s: int, width: int) -> tuple[int, int]:
    if type(env).__name__ == "MazeEnv":
        r, c = env.mdp.cells[s]
        return int(r), int(c)
    return s // width, s % width


def _label(env: Any, s: int, cell: np.ndarray) -> str:
    """A state's readable name: its cell on a grid, else Gymnasium's index of it (with Taxi's meaning of it)."""
    if cell[0] >= 0:
        return f"{cell[0] + 1}:{cell[1] + 1}"
    if type(env).__name__ == "TaxiEnv":
        row, col, passenger, dest = env.decode(s)
        places = "RGYB"
        where = "in the taxi" if passenger == 4 else f"at {places[passenger]}"
        return f"{s}: taxi {row + 1}:{col + 1}, passenger {where}, to {places[dest]}"
    return f"{s}"


def model_digest(mdp: TabularMDP) -> str:
    """sha256 of the arrays a run reads: a resume checks that Gymnasium still gives the model the run started on."""
    h = hashlib.sha256()
    for a in (mdp.next_state, mdp.prob, mdp.reward, mdp.terminal, mdp.goal, mdp.start_states, mdp.start_prob):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def environments_of(mdps: list[TabularMDP]) -> dict[str, dict[str, Any]]:
    """What the manifest records of each model read from Gymnasium: id, make kwargs, version and model digest."""
    return {m.name: {**m.source, "model": model_digest(m)} for m in mdps if m.source is not None}


def check_environments(run_dir: Path, recorded: dict[str, Any], now: dict[str, dict[str, Any]]) -> None:
    """Refuse to resume on a model that is not the one the run started on (another Gymnasium, say)."""
    for name, then in recorded.items():
        if now.get(name, {}).get("model") != then.get("model"):
            raise MwurlError(
                f"{run_dir}: {then.get('gym')} as Gymnasium {now.get(name, {}).get('gymnasium')} reads it is not the "
                f"model this run started on (Gymnasium {then.get('gymnasium')}); resume with that version"
            )


def write_maps(run_dir: Path, mdps: list[TabularMDP]) -> None:
    """The map of each grid environment in run_dir/mazes/<name>.txt, as a maze file's copy is kept (for figures)."""
    for m in mdps:
        if m.maze is not None:
            (run_dir / "mazes").mkdir(exist_ok=True)
            (run_dir / "mazes" / f"{m.name}.txt").write_text("\n".join(m.maze.rows) + "\n", encoding="utf-8")
