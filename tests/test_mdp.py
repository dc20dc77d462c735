"""The exact model: transitions, hand-computed values, Sutton & Barto's Example 4.1, Monte-Carlo agreement."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import CORRIDOR, GRIDWORLD4, MAZES, ROOT

from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import (
    EVENT_BUMP,
    EVENT_CLIFF,
    EVENT_HOLE,
    EVENT_NONE,
    Dynamics,
    Rewards,
    build_mdp,
    evaluate_policy,
    greedy_policy,
    optimal_values,
    stationary_reference,
    uniform_policy,
    value_iteration,
)

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3


@pytest.mark.parametrize("path", MAZES, ids=lambda p: p.stem)
@pytest.mark.parametrize("slip", [0.0, 2 / 3, 0.2])
def test_probabilities_sum_to_one_everywhere(path, slip):
    maze = load_maze(path)
    for cliff in ("teleport", "terminate"):
        mdp = build_mdp(maze, Dynamics(slip=slip, cliff=cliff))
        np.testing.assert_allclose(mdp.prob.sum(axis=2), 1.0, atol=1e-15)
        assert (mdp.prob >= 0).all()
        assert ((mdp.next_state >= 0) & (mdp.next_state < mdp.n_states)).all()
        assert mdp.prob.shape[2] <= 3


def test_corridor_by_hand():
    mdp = build_mdp(parse_maze(CORRIDOR), rewards=Rewards(step=-1, goal=0))
    s, mid = mdp.start, 1
    assert mdp.next_state[s, RIGHT, 0] == mid and mdp.reward[s, RIGHT, 0] == -1
    assert mdp.next_state[s, UP, 0] == s and mdp.event[s, UP, 0] == EVENT_BUMP
    pi = uniform_policy(mdp)
    # V_1(S) = -1, V_1(mid) = (3 * -1 + 0) / 4; V_2(S) = -1 + 3/4 V_1(S) + 1/4 V_1(mid).
    ev1, ev2 = evaluate_policy(mdp, pi, 1.0, 1), evaluate_policy(mdp, pi, 1.0, 2)
    np.testing.assert_allclose(ev1.values[:2], [-1.0, -0.75])
    np.testing.assert_allclose(ev2.value, -1.0 + 0.75 * -1.0 + 0.25 * -0.75)
    np.testing.assert_allclose(ev2.success_probability, 1 / 16)  # right, right
    np.testing.assert_allclose(evaluate_policy(mdp, pi, 0.5, 2).value, -1.0 + 0.5 * (0.75 * -1.0 + 0.25 * -0.75))
    assert optimal_values(mdp, 1.0, 1)[0][s] == -1.0
    assert optimal_values(mdp, 1.0, 5)[0][s] == -1.0  # one step then the free move into the goal


def test_sutton_barto_example_4_1_random_policy():
    """Figure 4.1 (k = infinity): the equiprobable random policy on the 4x4 gridworld, reward -1 per step."""
    mdp = build_mdp(parse_maze(GRIDWORLD4), rewards=Rewards(step=-1, goal=-1))
    values = evaluate_policy(mdp, uniform_policy(mdp), 1.0, 5000).values
    grid = np.zeros((4, 4))
    grid[mdp.cells[:, 0], mdp.cells[:, 1]] = values
    expected = [[0, -14, -20, -22], [-14, -18, -20, -20], [-20, -20, -18, -14], [-22, -20, -14, 0]]
    np.testing.assert_allclose(grid, expected, atol=1e-6)


def test_slip_splits_perpendicular_never_backwards():
    mdp = build_mdp(parse_maze("...\n.S.\n..G\n"), Dynamics(slip=0.4))
    s = mdp.start
    ends = {tuple(mdp.cells[mdp.next_state[s, UP, j]]): mdp.prob[s, UP, j] for j in range(3)}
    assert ends == {(0, 1): pytest.approx(0.6), (1, 0): pytest.approx(0.2), (1, 2): pytest.approx(0.2)}


def test_wind_pushes_up_from_the_starting_column():
    maze = parse_maze("....\n....\nS..G\n")
    mdp = build_mdp(maze, Dynamics(wind=(0, 1, 2, 0)))
    s = mdp.start
    assert tuple(mdp.cells[mdp.next_state[s, RIGHT, 0]]) == (2, 1)  # column 0 has no wind
    mid = mdp.state_of_cell[2, 1]
    assert tuple(mdp.cells[mdp.next_state[mid, RIGHT, 0]]) == (1, 2)  # column 1 pushes up by one
    assert tuple(mdp.cells[mdp.next_state[mdp.state_of_cell[2, 2], UP, 0]]) == (0, 2)  # stopped by the border


WINDY = (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)


def test_the_windy_gridworld_is_sutton_and_bartos_example_6_5():
    """15 steps at best (the book's figure); the epsilon-greedy (0.1) policy of Q* takes 17.05 steps on average
    (the book: about 17)."""
    mdp = build_mdp(load_maze(ROOT / "mazes" / "windy.txt"), Dynamics(wind=WINDY), Rewards(step=-1, goal=-1))
    assert optimal_values(mdp, 1.0, 200)[0][mdp.start] == pytest.approx(-15, abs=1e-12)
    assert optimal_values(mdp, 0.99, 200)[0][mdp.start] == pytest.approx(-13.994165, abs=1e-6)
    _, q = optimal_values(mdp, 1.0, 2000)
    best = np.isclose(q, q.max(axis=1, keepdims=True), atol=1e-9)
    policy = 0.9 * best / best.sum(axis=1, keepdims=True) + 0.1 / 4
    assert -evaluate_policy(mdp, policy, 1.0, 100_000).value == pytest.approx(17.05, abs=0.005)


def test_wind_blows_past_the_goal_and_only_the_cell_landed_on_counts():
    """Wind (0, 1, 2, 3) by column, read where the move starts; walls stop a push as the border does."""
    mdp = build_mdp(parse_maze("....\n..#G\n....\nSHGH\n"), Dynamics(wind=(0, 1, 2, 3)))

    def step(r: int, c: int, a: int) -> tuple[tuple[int, int], int]:
        s = mdp.state_of_cell[r, c]
        return tuple(int(x) for x in mdp.cells[mdp.next_state[s, a, 0]]), int(mdp.event[s, a, 0])

    assert step(3, 0, RIGHT) == ((3, 1), EVENT_HOLE)  # no wind in column 0: into the hole
    assert step(2, 1, DOWN) == ((2, 1), EVENT_NONE)  # into the hole, blown back out of it
    assert step(2, 2, DOWN) == ((2, 2), EVENT_NONE)  # into the goal, blown onward (the wall above stops the push)
    assert step(2, 2, UP) == ((2, 2), EVENT_BUMP)  # a bump; the wall stops the push too
    assert step(2, 3, DOWN) == ((0, 3), EVENT_NONE)  # pushed through the goal at (1, 3) to the border: not reached
    assert step(2, 1, UP) == ((0, 1), EVENT_NONE)  # the move and the push add up


def test_cliff_teleports_or_terminates():
    maze = load_maze(ROOT / "mazes" / "cliff.txt")
    rewards = Rewards(step=-1, goal=-1, cliff=-100)
    above = lambda mdp: mdp.state_of_cell[2, 1]  # noqa: E731
    tele = build_mdp(maze, Dynamics(cliff="teleport"), rewards)
    assert tele.next_state[above(tele), DOWN, 0] == tele.start
    assert tele.reward[above(tele), DOWN, 0] == -100 and tele.event[above(tele), DOWN, 0] == EVENT_CLIFF
    assert not tele.terminal[tele.start]
    term = build_mdp(maze, Dynamics(cliff="terminate"), rewards)
    assert term.terminal[term.next_state[above(term), DOWN, 0]]
    # The optimal path hugs the cliff: 13 steps at -1 each.
    assert optimal_values(tele, 1.0, 100)[0][tele.start] == -13.0


@pytest.mark.slow
def test_monte_carlo_agrees_with_exact_evaluation():
    mdp = build_mdp(
        load_maze(ROOT / "mazes" / "frozenlake4.txt"), Dynamics(slip=2 / 3), Rewards(step=0, goal=1, hole=0)
    )
    rng = np.random.default_rng(12345)
    pi = rng.dirichlet(np.ones(4), size=mdp.n_states)
    gamma, horizon, n = 0.95, 40, 20000
    exact = evaluate_policy(mdp, pi, gamma, horizon)
    returns, wins = np.zeros(n), np.zeros(n)
    for i in range(n):
        s, scale = mdp.start, 1.0
        for _ in range(horizon):
            a = rng.choice(4, p=pi[s])
            j = rng.choice(3, p=mdp.prob[s, a])
            returns[i] += scale * mdp.reward[s, a, j]
            scale *= gamma
            s = mdp.next_state[s, a, j]
            if mdp.terminal[s]:
                wins[i] = mdp.goal[s]
                break
    for estimate, truth in ((returns, exact.value), (wins, exact.success_probability)):
        se = estimate.std(ddof=1) / np.sqrt(n)
        assert abs(estimate.mean() - truth) < 4 * se


def test_the_stationary_reference_is_what_a_stationary_policy_can_reach():
    """FrozenLake 4x4, 100 steps: the best of the 4^11 stationary deterministic policies reaches the goal with
    probability 0.740165 (brute force), the non-stationary optimum 0.744190; on the tiny maze, the best of its 256
    deterministic policies, enumerated here."""
    lake = build_mdp(
        load_maze(ROOT / "mazes" / "frozenlake4.txt"), Dynamics(slip=2 / 3), Rewards(step=0, goal=1, hole=0)
    )
    assert stationary_reference(lake, 1.0, 100) == pytest.approx(0.740165, abs=5e-7)
    assert optimal_values(lake, 1.0, 100)[0][lake.start] == pytest.approx(0.744190, abs=5e-7)
    tiny = build_mdp(load_maze(ROOT / "mazes" / "tiny.txt"), Dynamics(slip=0.2), Rewards(step=-1, goal=0, hole=-10))
    live = np.flatnonzero(~tiny.terminal)
    best = -np.inf
    for actions in itertools.product(range(4), repeat=len(live)):
        policy = np.full((tiny.n_states, 4), 0.25)
        policy[live] = np.eye(4)[list(actions)]
        best = max(best, evaluate_policy(tiny, policy, 0.95, 50).value)
    assert stationary_reference(tiny, 0.95, 50) == pytest.approx(best, abs=1e-9)


@pytest.mark.parametrize("path", MAZES, ids=lambda p: p.stem)
def test_values_alone_are_the_values_computed_beside_the_success_probabilities(path):
    """success=False skips the probabilities in the same loop: the values are bitwise those of the full evaluation
    (random, greedy and uniform policies, two horizons), and the probabilities all 0."""
    mdp = build_mdp(load_maze(path), Dynamics(slip=0.2), Rewards(step=-1, goal=0, hole=-10))
    rng = np.random.default_rng(7)
    random = rng.random((mdp.n_states, 4))
    random /= random.sum(axis=1, keepdims=True)
    greedy = np.eye(4)[rng.integers(0, 4, mdp.n_states)]
    for policy, horizon in itertools.product([random, greedy, uniform_policy(mdp)], [7, 400]):
        full = evaluate_policy(mdp, policy, 0.97, horizon)
        alone = evaluate_policy(mdp, policy, 0.97, horizon, success=False)
        assert alone.values.tobytes() == full.values.tobytes()
        assert not alone.success.any() and full.success.max() > 0


def test_value_iteration_matches_long_finite_horizon():
    mdp = build_mdp(load_maze(ROOT / "mazes" / "dyna-maze.txt"), Dynamics(slip=0.1))
    v_star, q_star = value_iteration(mdp, 0.9)
    v_h, _ = optimal_values(mdp, 0.9, 2000)
    np.testing.assert_allclose(v_star, v_h, atol=1e-8)
    ev = evaluate_policy(mdp, greedy_policy(q_star), 0.9, 2000)
    np.testing.assert_allclose(ev.values, v_star, atol=1e-8)


def _gym_frozenlake_optimum(rows: list[str], horizon: int) -> float:
    """FrozenLake's model written independently, as Gymnasium builds it (actions left, down, right, up)."""
    n_r, n_c = len(rows), len(rows[0])
    moves = [(0, -1), (1, 0), (0, 1), (-1, 0)]
    n = n_r * n_c
    P = np.zeros((4, n, n))
    R = np.zeros((4, n, n))
    for r in range(n_r):
        for c in range(n_c):
            s = r * n_c + c
            for a in range(4):
                if rows[r][c] in "GH":
                    P[a, s, s] = 1.0
                    continue
                for b in ((a - 1) % 4, a, (a + 1) % 4):
                    nr, nc = min(max(r + moves[b][0], 0), n_r - 1), min(max(c + moves[b][1], 0), n_c - 1)
                    P[a, s, nr * n_c + nc] += 1 / 3
                    R[a, s, nr * n_c + nc] = 1.0 if rows[nr][nc] == "G" else 0.0
    v = np.zeros(n)
    for _ in range(horizon):
        v = np.max(np.einsum("ast,ast->as", P, R) + P @ v, axis=0)
    return float(v[0])


def test_frozenlake8_optimum_matches_an_independent_model():
    maze = load_maze(ROOT / "mazes" / "frozenlake8.txt")
    mdp = build_mdp(maze, Dynamics(slip=2 / 3), Rewards(step=0, goal=1, hole=0))
    ours = optimal_values(mdp, 1.0, 200)[0][mdp.start]
    theirs = _gym_frozenlake_optimum([row.replace(".", "F") for row in maze.rows], 200)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)
    assert 0.8 < ours < 1.0


def test_frozenlake4_optimum_is_the_known_14_over_17():
    """With gamma 1 and a long horizon, the best success probability on slippery FrozenLake 4x4 is 14/17."""
    mdp = build_mdp(
        load_maze(ROOT / "mazes" / "frozenlake4.txt"), Dynamics(slip=2 / 3), Rewards(step=0, goal=1, hole=0)
    )
    np.testing.assert_allclose(optimal_values(mdp, 1.0, 100_000)[0][mdp.start], 14 / 17, atol=1e-12)


def _plain_windy(moves: str, stochastic: bool, border: str = "bump", horizon: int = 200) -> float:
    """The windy gridworld's optimal expected steps, by plain dynamic programming over (row, col) written from the
    rules alone: bump (move, bump at the border, then the wind of the starting column pushes up, the border stops
    it) or clip (move plus push as one displacement, each coordinate clipped at the border)."""
    deltas = [(-1, 0), (0, 1), (1, 0), (0, -1)]
    if moves != "four":
        deltas = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]
    if moves == "king+stay":
        deltas.append((0, 0))
    rows, cols, goal = 7, 10, (3, 7)

    def outcomes(r, c, dr, dc):
        pushes = [(WINDY[c], 1.0)]
        if stochastic and WINDY[c] > 0:
            pushes = [(WINDY[c] + d, 1 / 3) for d in (-1, 0, 1)]
        if border == "clip":
            return [((min(max(r + dr - push, 0), rows - 1), min(max(c + dc, 0), cols - 1)), p) for push, p in pushes]
        nr, nc = r + dr, c + dc
        if not (0 <= nr < rows and 0 <= nc < cols):
            nr, nc = r, c
        return [((max(0, nr - push), nc), p) for push, p in pushes]

    value = {(r, c): 0.0 for r in range(rows) for c in range(cols)}
    for _ in range(horizon):
        value = {
            cell: 0.0 if cell == goal else min(sum(p * (1 + value[n]) for n, p in outcomes(*cell, *d)) for d in deltas)
            for cell in value
        }
    return value[(3, 0)]


@pytest.mark.parametrize(
    "moves, stochastic, border, expected",
    [
        ("four", False, "bump", 15),  # Example 6.5: the book's 15
        ("king", False, "bump", 7),  # Exercise 6.9: 7 (the book gives no number)
        ("king+stay", False, "bump", 7),
        ("four", True, "bump", 20.6283),  # Exercise 6.10, four moves: the same under both rules
        ("four", True, "clip", 20.6283),
        ("king", True, "bump", 11.8198),  # Exercise 6.10 with king's moves: the rules differ
        ("king", True, "clip", 10.9646),
        ("king", False, "clip", 7),
    ],
)
def test_kings_moves_and_stochastic_wind_have_the_optima_of_plain_dynamic_programming(
    moves, stochastic, border, expected
):
    """Sutton & Barto's Exercises 6.9 (king's moves, a ninth move that stays changes nothing here) and 6.10
    (stochastic wind), under both rules for a windy move at the border (dynamics.wind_border, which the book leaves
    open): mwurl's model gives the optimum a plain grid recursion does, to 1e-9."""
    dynamics = Dynamics(wind=WINDY, moves=moves, stochastic_wind=stochastic, wind_border=border)
    mdp = build_mdp(load_maze(ROOT / "mazes" / "windy.txt"), dynamics, Rewards(step=-1, goal=-1))
    assert mdp.n_actions == {"four": 4, "king": 8, "king+stay": 9}[moves]
    np.testing.assert_allclose(mdp.prob.sum(axis=2), 1.0, atol=1e-12)
    steps = -optimal_values(mdp, 1.0, 200)[0][mdp.start]
    assert steps == pytest.approx(_plain_windy(moves, stochastic, border), abs=1e-9)
    assert steps == pytest.approx(expected, abs=5e-5)


def test_a_kings_slip_turns_a_right_angle_and_a_stay_never_slips():
    mdp = build_mdp(parse_maze("...\n.S.\n..G\n"), Dynamics(slip=0.4, moves="king+stay"))
    s = mdp.start
    where = {
        mdp.actions[a]: {
            tuple(mdp.cells[t]) for t, p in zip(mdp.next_state[s, a], mdp.prob[s, a], strict=True) if p > 0
        }
        for a in range(mdp.n_actions)
    }
    assert where["up-right"] == {(0, 2), (0, 0), (2, 2)}  # intended, and turned to up-left and down-right
    assert where["up"] == {(0, 1), (1, 0), (1, 2)}
    assert where["stay"] == {(1, 1)} and mdp.prob[s, mdp.actions.index("stay"), 0] == 1.0
