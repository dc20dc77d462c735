"""Maze + dynamics + rewards -> `TabularMDP` arrays; exact finite-horizon evaluation, optimum and value iteration."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.maze import (
    ACTIONS,
    CLIFF,
    END_CELLS,
    GOAL,
    HOLE,
    KING_ACTIONS,
    KING_MOVES,
    MOVES,
    STAY,
    WALL,
    Maze,
)
from mwurl_cli.params import Check, param, prob
from mwurl_cli.signals import check as check_signals

N_OUTCOMES = 3  # the intended move and its two slips
#: What happened on a transition, stored per outcome in `TabularMDP.event`.
EVENT_NONE, EVENT_BUMP, EVENT_GOAL, EVENT_HOLE, EVENT_CLIFF = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class Dynamics:
    """How the agent moves."""

    slip: float = prob(
        0.0,
        "probability of slipping: the intended move happens with 1 - slip, each perpendicular one with slip/2 "
        "(FrozenLake: 2/3)",
        hi_open=True,
    )
    wind: tuple[int, ...] | None = param(
        None,
        "upward push per column, one integer >= 0 per column, read from the column the move starts in (null: no wind)",
        Check(0, None),
    )
    cliff: str = param(
        "teleport",
        "entering a cliff cell sends the agent back to the start (teleport) or ends the episode (terminate)",
        Check(choices=("teleport", "terminate")),
    )
    moves: str = param(
        "four",
        "the actions: four (up, right, down, left), king (the eight compass moves, Sutton & Barto Exercise 6.9) or "
        "king+stay (and a ninth that stays put); a slip turns a move by a right angle, never a stay",
        Check(choices=("four", "king", "king+stay")),
    )
    stochastic_wind: bool = param(
        False,
        "in a column with wind, the push is the column's wind, one more or one less, each with probability 1/3 "
        "(Sutton & Barto Exercise 6.10); needs wind",
        Check(),
    )
    wind_border: str = param(
        "bump",
        "how a windy move meets the border, which the book leaves open: bump (the move first, bumping at a wall or "
        "the border, then the push, stopped by them) or clip (one displacement, move plus push, clipped at the "
        "border, as common implementations do); they differ only on moves that cross the border",
        Check(choices=("bump", "clip")),
    )

    def action_set(self) -> tuple[tuple[str, ...], tuple[tuple[int, int], ...], int]:
        """The action names, their (row, column) moves, and the turn of a slip in steps of the compass (a right
        angle: 1 of 4 moves, 2 of 8); "stay" is last and never slips."""
        if self.moves == "four":
            return ACTIONS, MOVES, 1
        if self.moves == "king":
            return KING_ACTIONS, KING_MOVES, 2
        return (*KING_ACTIONS, STAY), (*KING_MOVES, (0, 0)), 2

    def pushes(self, column: int) -> tuple[tuple[int, float], ...]:
        """The upward pushes of a move that starts in `column`, with their probabilities."""
        wind = self.wind[column] if self.wind is not None else 0
        if self.stochastic_wind and wind > 0:
            return ((wind, 1 / 3), (wind + 1, 1 / 3), (wind - 1, 1 / 3))
        return ((wind, 1.0),)


#: The largest reward magnitude: with at most 10^7 steps an episode's return stays far from overflow and exact.
REWARD_MAX = 1e6


@dataclass(frozen=True)
class Rewards:
    """The reward of a transition, by what it does; exactly one of these applies to each transition."""

    step: float = param(
        -1.0,
        "a move that enters no goal, hole or cliff and bumps into no wall",
        Check(-REWARD_MAX, REWARD_MAX),
    )
    goal: float = param(0.0, "the move into a goal cell (the episode ends)", Check(-REWARD_MAX, REWARD_MAX))
    hole: float = param(-100.0, "the move into a hole (the episode ends)", Check(-REWARD_MAX, REWARD_MAX))
    cliff: float = param(-100.0, "the move into a cliff cell", Check(-REWARD_MAX, REWARD_MAX))
    bump: float | None = param(
        None,
        "a move into a wall or the border, the agent stays (null: the same as step)",
        Check(-REWARD_MAX, REWARD_MAX),
    )


@dataclass(frozen=True, eq=False, kw_only=True)
class TabularMDP:
    """A finite MDP as arrays: a maze (every non-wall cell a state, numbered in row-major order) or a model read from
    elsewhere (a Gymnasium environment, see `gym_import`).

    next_state (S, A, K) int64, prob (S, A, K), reward (S, A, K), event (S, A, K) int8: the (at most) K outcomes of
    each state-action (a maze has 3; an outcome of probability 0 is padding); terminal (S,), goal (S,) bool; the
    start distribution: start_states (int64) with start_prob; cells (S, 2) (row, col) of each state on the grid drawn,
    -1 where a state has none; state_of_cell (H, W) with -1 for walls and cells that are no state; `maze`: the grid
    drawn (None where the model has none); `actions`: the action names. Terminal states loop to themselves with
    probability 1 and reward 0. `source`: where a model that is no maze file came from (shown in results folders).
    """

    maze: Maze | None
    next_state: np.ndarray
    prob: np.ndarray
    reward: np.ndarray
    event: np.ndarray
    terminal: np.ndarray
    goal: np.ndarray
    start_states: np.ndarray
    start_prob: np.ndarray
    cells: np.ndarray
    state_of_cell: np.ndarray | None
    dynamics: Dynamics = field(default_factory=Dynamics)
    rewards: Rewards = field(default_factory=Rewards)
    name: str = ""
    actions: tuple[str, ...] = ACTIONS
    labels: tuple[str, ...] | None = None
    source: dict | None = None

    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def start(self) -> int:
        """The start state of a model with one (every maze file); a start distribution has none."""
        if len(self.start_states) != 1:
            raise ValueError(f"{self.name} starts from a distribution over {len(self.start_states)} states")
        return int(self.start_states[0])

    def from_start(self, values: np.ndarray) -> float:
        """The expectation of per-state `values` (S,) over the start distribution (exactly values[start] for one)."""
        return at_start(values, self.start_states, self.start_prob)

    def label(self, s: int) -> str:
        """A readable name of state s: its cell, or the model's own label."""
        if self.labels is not None:
            return self.labels[s]
        r, c = self.cells[s]
        return f"{r + 1}:{c + 1}"

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]

    def expected_reward(self) -> np.ndarray:
        """Immediate expected reward sum_s' P(s'|s,a) R(s,a,s'), shape (S, A); 0 in terminal states."""
        return np.einsum("saj,saj->sa", self.prob, self.reward)


def build_mdp(maze: Maze, dynamics: Dynamics | None = None, rewards: Rewards | None = None) -> TabularMDP:
    """Build the transition and reward arrays of `maze` under `dynamics` and `rewards`.

    The outcomes of a state-action are the intended move and its two slips, times the wind's pushes (one push, or
    three with stochastic wind): K = 3 or 9, an outcome of probability 0 being padding."""
    dynamics = dynamics or Dynamics()
    rewards = rewards or Rewards()
    names = dynamics.action_set()[0]
    cells = np.array([(r, c) for r in range(maze.height) for c in range(maze.width) if maze.rows[r][c] != WALL])
    state_of_cell = np.full((maze.height, maze.width), -1, dtype=np.int64)
    state_of_cell[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    shape = (len(cells), len(names), N_OUTCOMES * (3 if dynamics.stochastic_wind else 1))
    next_state, prob = np.zeros(shape, dtype=np.int64), np.zeros(shape)
    reward, event = np.zeros(shape), np.zeros(shape, dtype=np.int8)
    kinds = [maze.rows[r][c] for r, c in cells]
    terminal = np.array([k in END_CELLS for k in kinds])
    goal = np.array([k == GOAL for k in kinds])
    start = int(state_of_cell[maze.start])
    for s, (r, c) in enumerate(cells):
        if terminal[s]:
            next_state[s, :, :] = s
            prob[s, :, 0] = 1.0
            continue
        for a in range(len(names)):
            outcomes = _outcomes(maze, (int(r), int(c)), a, dynamics)
            for j, (cell, ev, q) in enumerate(outcomes):
                next_state[s, a, j] = (
                    start if ev == EVENT_CLIFF and dynamics.cliff == "teleport" else state_of_cell[cell]
                )
                prob[s, a, j], event[s, a, j], reward[s, a, j] = q, ev, _reward_of(ev, rewards)
            next_state[s, a, len(outcomes) :] = next_state[s, a, 0]  # padding (probability 0): a state it can reach
    return TabularMDP(
        maze=maze,
        next_state=next_state,
        prob=prob,
        reward=reward,
        event=event,
        terminal=terminal,
        goal=goal,
        start_states=np.array([start], dtype=np.int64),
        start_prob=np.ones(1),
        cells=cells,
        state_of_cell=state_of_cell,
        dynamics=dynamics,
        rewards=rewards,
        name=maze.name,
        actions=names,
    )


def _outcomes(
    maze: Maze, cell: tuple[int, int], a: int, dynamics: Dynamics
) -> list[tuple[tuple[int, int], int, float]]:
    """(cell landed on, event, probability) of each outcome of action a from `cell`: the intended move and the two
    slips at right angles (never backwards; a stay stays), each with the wind's pushes."""
    _, moves, turn = dynamics.action_set()
    compass = len(KING_MOVES) if turn == 2 else len(MOVES)
    p = dynamics.slip
    slips = (
        ((a, 1.0),) if a >= compass else ((a, 1.0 - p), ((a - turn) % compass, p / 2), ((a + turn) % compass, p / 2))
    )
    move = _clipped if dynamics.wind_border == "clip" else _move
    return [(*move(maze, cell, moves[d], push), q * w) for d, q in slips for push, w in dynamics.pushes(cell[1])]


def landed(mdp: TabularMDP, s: int, a: int, j: int) -> tuple[int, int]:
    """The cell outcome j of action a in state s of a maze lands on: the cliff cell itself where a cliff sends the
    agent back to the start (its next state)."""
    r, c = (int(x) for x in mdp.cells[s])
    return _outcomes(mdp.maze, (r, c), a, mdp.dynamics)[j][0]


def _move(maze: Maze, cell: tuple[int, int], move: tuple[int, int], push: int) -> tuple[tuple[int, int], int]:
    """Where a move from `cell` ends, and its event.

    First the move: into a wall or across the border it bumps, and the agent stays. Then the wind pushes it up by
    `push` cells (the wind of the column the move started in, Sutton & Barto's Example 6.5), one cell at a time,
    stopped by the border or a wall. So on the bottom row a move down in a column of wind 1 bumps and is then
    pushed a row up, where one displacement clipped at the border would leave the agent on the bottom row. Only the
    cell landed on counts: a goal, hole or cliff the move entered or the push passed through does not end the step
    there, so a move into the goal that the wind blows onward does not reach it."""
    r, c = cell
    nr, nc = r + move[0], c + move[1]
    bumped = maze.cell(nr, nc) == WALL
    if bumped:
        nr, nc = r, c
    for _ in range(push):
        if maze.cell(nr - 1, nc) == WALL:
            break
        nr -= 1
    events = {GOAL: EVENT_GOAL, HOLE: EVENT_HOLE, CLIFF: EVENT_CLIFF}
    return (nr, nc), events.get(maze.cell(nr, nc), EVENT_BUMP if bumped else EVENT_NONE)


def _clipped(maze: Maze, cell: tuple[int, int], move: tuple[int, int], push: int) -> tuple[tuple[int, int], int]:
    """Where a move from `cell` ends under `wind_border: clip`, and its event: the move and the push as one
    displacement, each coordinate clipped at the border (so a move down from the bottom row in a column of wind 1
    stays on the bottom row, and a diagonal move along the border slides); a wall landed on is bumped into (the agent
    stays). The event is a bump where the move itself runs into a wall or the border, as with `bump`."""
    r, c = cell
    nr = min(max(r + move[0] - push, 0), maze.height - 1)
    nc = min(max(c + move[1], 0), maze.width - 1)
    bumped = maze.cell(r + move[0], c + move[1]) == WALL
    if maze.cell(nr, nc) == WALL:
        nr, nc = r, c
    events = {GOAL: EVENT_GOAL, HOLE: EVENT_HOLE, CLIFF: EVENT_CLIFF}
    return (nr, nc), events.get(maze.cell(nr, nc), EVENT_BUMP if bumped else EVENT_NONE)


def _reward_of(ev: int, rewards: Rewards) -> float:
    if ev == EVENT_GOAL:
        return rewards.goal
    if ev == EVENT_HOLE:
        return rewards.hole
    if ev == EVENT_CLIFF:
        return rewards.cliff
    if ev == EVENT_BUMP:
        return rewards.step if rewards.bump is None else rewards.bump
    return rewards.step


def at_start(values: np.ndarray, states: np.ndarray, prob: np.ndarray) -> float:
    """sum_i prob[i] values[states[i]]: values[states[0]] itself for a single start (so a maze's -0.0 stays -0.0)."""
    if len(states) == 1:
        return float(values[states[0]])
    return float(np.dot(prob, values[states]))


@dataclass(frozen=True)
class Evaluation:
    """Exact finite-horizon evaluation of one policy from every state: values (S,), success (S,); the start
    distribution (states, probabilities) that `value` and `success_probability` average over."""

    values: np.ndarray
    success: np.ndarray
    start_states: np.ndarray
    start_prob: np.ndarray

    @property
    def value(self) -> float:
        """E[sum_{t<H} gamma^t r_t | start, pi]."""
        return at_start(self.values, self.start_states, self.start_prob)

    @property
    def success_probability(self) -> float:
        """P(a goal is reached within H steps | start, pi)."""
        return at_start(self.success, self.start_states, self.start_prob)


#: An exact evaluation or optimum runs in pieces of about this many outcome-steps (outcomes of a state times steps of
#: the backward induction; a few hundred million a second on this project's machine): between pieces it returns to
#: Python, where a signal is seen (a compiled call cannot be interrupted), whatever the maze and the horizon. The
#: pieces compute the same sums in the same order as one whole call: the numbers are bitwise those of one call.
PIECE_OUTCOME_STEPS = 1 << 26


def evaluate_policy(
    mdp: TabularMDP, policy: np.ndarray, gamma: float, horizon: int, success: bool = True
) -> Evaluation:
    """Evaluate a stochastic policy (S, A) exactly over `horizon` steps by backward induction: its values and, unless
    success=False (then all 0), its probabilities of reaching a goal. Runs in pieces (see PIECE_OUTCOME_STEPS)."""
    s, a, k = mdp.prob.shape
    weight = (policy[:, :, None] * mdp.prob).reshape(s, a * k)
    r_pi = np.einsum("sa,saj,saj->s", policy, mdp.prob, mdp.reward)
    exact = kernel_module("mwurl_cli.model.exact")

    if mdp.prob.size * int(horizon) <= PIECE_OUTCOME_STEPS:  # one piece: one call (a small maze's is a few us)
        args = (mdp.next_state.reshape(s, a * k), weight, r_pi, mdp.terminal, mdp.goal, float(gamma), int(horizon))
        return Evaluation(*exact.evaluate_whole(*args, success), mdp.start_states, mdp.start_prob)
    outcomes = exact.kept_outcomes(mdp.next_state.reshape(s, a * k), weight, float(gamma))
    arrays = exact.start_arrays(mdp.goal, success)
    per = max(1, PIECE_OUTCOME_STEPS // max(1, int(outcomes[0].sum())))
    for first in range(0, int(horizon), per):
        settled, arrays = exact.induction(
            outcomes, r_pi, mdp.terminal, arrays, success, first, min(int(horizon), first + per)
        )
        if settled:
            break
        check_signals()
    return Evaluation(arrays[0], arrays[1], mdp.start_states, mdp.start_prob)


def optimal_values(mdp: TabularMDP, gamma: float, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Best expected return over all policies within `horizon` steps: V_H (S,) and Q_H (S, A) of the first step.
    Runs in pieces (see PIECE_OUTCOME_STEPS), with the numbers of one call."""
    exact = kernel_module("mwurl_cli.model.exact")

    n, a, k = mdp.prob.shape
    v, v_new, q = np.zeros(n), np.zeros(n), np.zeros((n, a))
    per = max(1, PIECE_OUTCOME_STEPS // (n * a * k))
    for first in range(0, int(horizon), per):
        v, v_new = exact.optimal_steps(
            mdp.next_state,
            mdp.prob,
            mdp.reward,
            mdp.terminal,
            float(gamma),
            (v, v_new, q),
            min(int(horizon), first + per) - first,
        )
        check_signals()
    return v, q


def value_iteration(
    mdp: TabularMDP, gamma: float, tol: float = 1e-10, max_iter: int = 1_000_000
) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-horizon V* (S,) and Q* (S, A) for gamma < 1, to within `tol` of the fixed point."""
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"value iteration needs gamma in [0, 1), got {gamma}")
    v = np.zeros(mdp.n_states)
    live = ~mdp.terminal
    threshold = tol * (1.0 - gamma) / max(gamma, 1e-12)
    for _ in range(max_iter):
        check_signals()  # an iteration is whole-array numpy: a stop is seen between them
        q = np.einsum("saj,saj->sa", mdp.prob, mdp.reward + gamma * v[mdp.next_state])
        q[~live] = 0.0
        v_new = q.max(axis=1)
        done = np.max(np.abs(v_new - v)) < threshold
        v = v_new
        if done:
            break
    return v, q


def stationary_reference(mdp: TabularMDP, gamma: float, horizon: int, q_horizon: np.ndarray | None = None) -> float:
    """The value from the start, over `horizon` steps, of the greedy policy (ties split evenly) of the discounted
    Q* (value iteration) for gamma < 1, or of the `horizon`-step Q for gamma = 1: the best first action, always.

    A stationary policy, as every learner here deploys, cannot in general reach the finite-horizon optimum (which
    may act differently as the end nears); a learner at this reference has learned what a stationary policy can.
    On FrozenLake 4x4 (slip 2/3, 100 steps) it is 0.740165, the best of all 4^11 stationary deterministic policies
    (by brute force), against the optimum 0.744190. `q_horizon`: the horizon's Q, where it is already computed."""
    if gamma < 1.0:
        q = value_iteration(mdp, gamma)[1]
    else:
        q = q_horizon if q_horizon is not None else optimal_values(mdp, gamma, horizon)[1]
    return evaluate_policy(mdp, greedy_policy(q), gamma, horizon, success=False).value


def uniform_policy(mdp: TabularMDP) -> np.ndarray:
    """The uniform random policy, shape (S, A)."""
    return np.full((mdp.n_states, mdp.n_actions), 1.0 / mdp.n_actions)


def greedy_policy(q: np.ndarray) -> np.ndarray:
    """The greedy policy of Q (S, A) with ties split evenly: the exact mean of uniform random tie-breaking.

    The numbers of `(q == q.max(1, keepdims=True)) / that.sum(1, keepdims=True)`, bit for bit (a row with a NaN is
    all NaN, as there), in a kernel: a method's policy is taken at every evaluation point, and numpy's four whole-
    array steps cost 10 us on a small maze against 1.3 us."""
    exact = kernel_module("mwurl_cli.model.exact")

    return exact.greedy(np.asarray(q, dtype=np.float64))
