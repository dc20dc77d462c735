"""§4.3's reward strategies R_k(s, a, s'): built-in, selectable and scalable in YAML, as arrays over outcomes."""

from __future__ import annotations

from collections import deque

import numpy as np

from mwurl_cli.model.maze import CLIFF, GOAL, HOLE, MOVES, WALL
from mwurl_cli.model.mdp import EVENT_BUMP, EVENT_CLIFF, EVENT_HOLE, TabularMDP

STRATEGIES = {
    "task": "the maze's own reward",
    "progress": "+1 when a move shortens the shortest-path distance to the nearest goal, -1 when it lengthens it "
    "(on a Gymnasium model: the fewest transitions to a goal)",
    "safety": "-1 on entering, or moving next to, a hole or cliff (on a Gymnasium model: a failed end, or a state "
    "one step from one)",
    "energy": "-1 per step",
    "bump": "-1 on hitting a wall",
}


def strategy_rewards(mdp: TabularMDP, name: str) -> np.ndarray:
    """The reward of strategy `name` for every outcome, shape (S, A, 3); 0 in terminal states."""
    live = ~mdp.terminal[:, None, None] & np.ones_like(mdp.reward, dtype=bool)
    if name == "task":
        r = mdp.reward.copy()
    elif name == "progress":
        d = goal_distances(mdp)
        here = d[:, None, None]
        there = d[mdp.next_state]
        r = np.where(there < here, 1.0, np.where(there > here, -1.0, 0.0))
    elif name == "safety":
        near = hazard_neighbours(mdp)
        entered = (mdp.event == EVENT_HOLE) | (mdp.event == EVENT_CLIFF)
        r = -(entered | near[mdp.next_state]).astype(float)
    elif name == "energy":
        r = -np.ones_like(mdp.reward)
    elif name == "bump":
        r = -(mdp.event == EVENT_BUMP).astype(float)
    else:
        raise ValueError(f"unknown strategy {name!r}")
    return np.where(live, r, 0.0)


def goal_distances(mdp: TabularMDP) -> np.ndarray:
    """Shortest-path distance (S,) from each state to the nearest goal, through cells that are not walls, holes or
    cliffs; a hole, a cliff cell or a cell cut off from every goal is at distance inf. On a model that is no maze
    file (a Gymnasium environment), the fewest transitions of positive probability to a goal state."""
    if mdp.source is not None:
        return _graph_distances(mdp)
    maze = mdp.maze
    dist = np.full(mdp.n_states, np.inf)
    queue = deque()
    for r, c in maze.cells(GOAL):
        dist[mdp.state_of_cell[r, c]] = 0
        queue.append((r, c))
    while queue:
        r, c = queue.popleft()
        here = dist[mdp.state_of_cell[r, c]]
        for dr, dc in MOVES:
            nr, nc = r + dr, c + dc
            if maze.cell(nr, nc) in (WALL, HOLE, CLIFF, GOAL):
                continue
            s = mdp.state_of_cell[nr, nc]
            if dist[s] == np.inf:
                dist[s] = here + 1
                queue.append((nr, nc))
    return dist


def _graph_distances(mdp: TabularMDP) -> np.ndarray:
    """Breadth-first search backwards from the goal states over every outcome of positive probability."""
    dist = np.full(mdp.n_states, np.inf)
    dist[mdp.goal] = 0
    frontier = mdp.goal.copy()
    possible = mdp.prob > 0
    for d in range(1, mdp.n_states + 1):
        leads = (possible & frontier[mdp.next_state]).any(axis=(1, 2)) & ~mdp.terminal & (dist == np.inf)
        if not leads.any():
            break
        dist[leads] = d
        frontier = leads
    return dist


def hazard_neighbours(mdp: TabularMDP) -> np.ndarray:
    """(S,) whether a state is a hole or cliff cell or 4-adjacent to one; on a model that is no maze file, whether
    some action from it can end the episode in failure (enter a hole) in one step."""
    if mdp.source is not None:
        return ((mdp.event == EVENT_HOLE) & (mdp.prob > 0)).any(axis=(1, 2))
    maze = mdp.maze
    near = np.zeros(mdp.n_states, dtype=bool)
    for s, (r, c) in enumerate(mdp.cells):
        cells = [(r, c)] + [(r + dr, c + dc) for dr, dc in MOVES]
        near[s] = any(maze.cell(*cell) in (HOLE, CLIFF) for cell in cells)
    return near
