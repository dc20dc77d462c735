"""mwurl mazes as Gymnasium environments (needs the optional extra: pip install 'mwurl[gym]').

Importing this module registers ``mwurl/Maze-v0`` (unless something already did), so that::

    import gymnasium, mwurl_cli.gym
    env = gymnasium.make("mwurl/Maze-v0", maze="mazes/cliff.txt", slip=0.1)

is a maze file under mwurl's dynamics and rewards (the keys of a config's ``dynamics`` and ``rewards`` sections:
``slip``, ``wind``, ``cliff``, ``moves``, ``stochastic_wind`` as keyword arguments, the rewards as one mapping,
``rewards={"step": -1}``). The states are the maze's non-wall cells in row-major order, the actions up, right,
down, left (or the king's moves, with ``moves="king"``); ``P`` is in Gymnasium's
own format (probability, next state, reward, terminated), with the start in ``initial_state_distrib``, as
Gymnasium's toy-text environments have them; so an exported maze imports back (``gym:mwurl/Maze-v0?maze=...``) to
the same model. Episodes end on entering a goal or hole (or a cliff with ``cliff="terminate"``) and are truncated
after ``max_episode_steps`` (200 unless given to ``gymnasium.make``). ``render_mode`` ``ansi`` (text) or
``rgb_array`` (a numpy image; no pygame needed).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from mwurl_cli.errors import MwurlError
from mwurl_cli.model.gym_import import MAZE_ENV_ID, register
from mwurl_cli.model.maze import CLIFF, GOAL, HOLE, START, WALL, load_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp

ENV_ID = MAZE_ENV_ID
CELL_PIXELS = 16
COLOURS = {
    WALL: (51, 51, 51),
    GOAL: (26, 150, 65),
    HOLE: (44, 123, 182),
    CLIFF: (215, 25, 28),
    START: (200, 230, 200),
    ".": (240, 240, 240),
}
AGENT = (250, 180, 0)


class MazeEnv(gymnasium.Env):
    """A maze file under mwurl's dynamics and rewards as a Gymnasium environment (see the module)."""

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        maze: str,
        slip: float = 0.0,
        wind: list[int] | None = None,
        cliff: str = "teleport",
        moves: str = "four",
        stochastic_wind: bool = False,
        rewards: dict[str, float] | None = None,
        render_mode: str | None = None,
    ):
        from mwurl_cli.config.load import Where, validate_section

        where = Where(f"{ENV_ID}({maze})", None)
        given = {"slip": slip, "wind": wind, "cliff": cliff, "moves": moves, "stochastic_wind": stochastic_wind}
        dynamics = validate_section(Dynamics, given, ("dynamics",), where)
        reward = validate_section(Rewards, dict(rewards or {}), ("rewards",), where)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise MwurlError(f"{ENV_ID}: render_mode {render_mode!r}; use one of {self.metadata['render_modes']}")
        self.maze = load_maze(maze)
        if dynamics.wind is not None and len(dynamics.wind) != self.maze.width:
            raise MwurlError(
                f"{ENV_ID}({maze}): wind lists {len(dynamics.wind)} columns; the maze is {self.maze.width} wide"
            )
        if dynamics.stochastic_wind and dynamics.wind is None:
            raise MwurlError(f"{ENV_ID}({maze}): stochastic_wind varies the wind, but wind gives none")
        self.mdp = build_mdp(self.maze, dynamics, reward)
        n = self.mdp.n_states
        self.observation_space = spaces.Discrete(n)
        self.action_space = spaces.Discrete(self.mdp.n_actions)
        self.render_mode = render_mode
        self.initial_state_distrib = np.zeros(n)
        self.initial_state_distrib[self.mdp.start] = 1.0
        self.P = {s: {a: self._outcomes(s, a) for a in range(self.mdp.n_actions)} for s in range(n)}
        self.s, self.lastaction = self.mdp.start, None

    def _outcomes(self, s: int, a: int) -> list[tuple[float, int, float, bool]]:
        m = self.mdp
        if m.terminal[s]:
            return [(1.0, s, 0.0, True)]
        return [
            (float(p), int(t), float(r), bool(m.terminal[t]))
            for p, t, r in zip(m.prob[s, a], m.next_state[s, a], m.reward[s, a], strict=True)
            if p > 0.0
        ]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.s, self.lastaction = self.mdp.start, None
        return int(self.s), {"prob": 1.0}

    def step(self, action: int):
        outcomes = self.P[self.s][int(action)]
        i = int(np.searchsorted(np.cumsum([p for p, *_ in outcomes]), self.np_random.random(), side="right"))
        p, s, r, terminated = outcomes[min(i, len(outcomes) - 1)]
        self.s, self.lastaction = s, int(action)
        return int(s), r, terminated, False, {"prob": p}

    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None:
            gymnasium.logger.warn("render() was called without a render_mode (ansi or rgb_array)")
            return None
        r, c = self.mdp.cells[self.s]
        if self.render_mode == "ansi":
            rows = [list(row) for row in self.maze.rows]
            rows[r][c] = "@"
            moved = "" if self.lastaction is None else f"  ({self.mdp.actions[self.lastaction].capitalize()})\n"
            return moved + "\n".join("".join(row) for row in rows) + "\n"
        image = np.array([[COLOURS[ch] for ch in row] for row in self.maze.rows], dtype=np.uint8)
        image[r, c] = AGENT
        return np.repeat(np.repeat(image, CELL_PIXELS, axis=0), CELL_PIXELS, axis=1)


register(gymnasium)
