"""Properties over random input: random mazes give valid models matching Monte Carlo; random configs load or are
refused with MwurlError, never anything else."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from conftest import ROOT
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mwurl_cli.config.load import TOP_KEYS, parse_config
from mwurl_cli.errors import MwurlError
from mwurl_cli.folder.csvs import format_episode_rows, format_rows
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy, greedy_policy


@st.composite
def mazes(draw):
    h, w = draw(st.integers(1, 6)), draw(st.integers(2, 6))
    cells = draw(st.lists(st.sampled_from("..#HC"), min_size=h * w, max_size=h * w))
    s, g = draw(st.lists(st.integers(0, h * w - 1), min_size=2, max_size=2, unique=True))
    cells[s], cells[g] = "S", "G"
    return "\n".join("".join(cells[r * w : (r + 1) * w]) for r in range(h)) + "\n"


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mazes(), st.floats(0, 0.9), st.sampled_from(["teleport", "terminate"]), st.integers(0, 2**32 - 1))
def test_random_mazes_give_valid_models_that_match_monte_carlo(text, slip, cliff, seed):
    try:
        maze = parse_maze(text)
    except MwurlError:
        assume(False)
    mdp = build_mdp(maze, Dynamics(slip=slip, cliff=cliff), Rewards(step=-1, goal=2, hole=-3, cliff=-5, bump=-2))
    np.testing.assert_allclose(mdp.prob.sum(axis=2), 1.0, atol=1e-12)
    rng = np.random.default_rng(seed)
    pi = rng.dirichlet(np.ones(4), size=mdp.n_states)
    horizon, n = 8, 600
    exact = evaluate_policy(mdp, pi, 0.9, horizon).value
    returns = np.zeros(n)
    cum = pi.cumsum(axis=1)
    for i in range(n):
        s, scale = mdp.start, 1.0
        for _ in range(horizon):
            a = min(int(np.searchsorted(cum[s], rng.random(), side="right")), 3)
            j = rng.choice(3, p=mdp.prob[s, a])
            returns[i] += scale * mdp.reward[s, a, j]
            scale *= 0.9
            s = mdp.next_state[s, a, j]
            if mdp.terminal[s]:
                break
    se = max(returns.std(ddof=1) / np.sqrt(n), 1e-9)
    assert abs(returns.mean() - exact) < 5 * se + 1e-9


KEYS = [
    *TOP_KEYS,
    "slip",
    "alpha",
    "eta",
    "q-learning",
    "grid-experts",
    "policy-experts",
    "reward-experts",
    "bogus",
]
leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 500),
    st.floats(allow_nan=True),
    st.text(max_size=8),
    st.just(f"{ROOT}/mazes/tiny.txt"),
    st.just("2/3"),
    st.just("1/0"),
)
values = st.recursive(
    leaves,
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(KEYS), inner, max_size=4)),
    max_leaves=12,
)


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(KEYS), values, max_size=8), st.lists(st.text(max_size=12), max_size=2))
def test_random_configs_load_or_raise_mwurl_error(raw, overrides):
    text = yaml.safe_dump(raw)
    try:
        config = parse_config(text, "c.yaml", overrides)
    except MwurlError as e:
        assert str(e) and "\n" not in str(e)
        return
    assert config.methods and config.mazes


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_random_yaml_text_loads_or_raises_mwurl_error(text):
    try:
        parse_config(text, "c.yaml")
    except MwurlError as e:
        assert str(e).startswith("c.yaml")


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(st.text(max_size=8), st.text(max_size=8), st.integers(0, 10**5)),
    st.integers(0, 10**9),
    st.lists(st.tuples(st.floats(), st.floats(), st.integers(0, 10**7), st.integers(0, 1)), max_size=30),
)
def test_fast_episode_rows_are_the_csv_module_s_bytes(key, first, rows):
    """The writer's fast path formats exactly as csv.writer does, for any key (commas, quotes, %, newlines) and any
    floats (nan, inf, -0.0, subnormals)."""
    columns = [list(c) for c in zip(*rows, strict=True)] if rows else [[], [], [], []]
    expected = format_rows([(*key, first + i, *row) for i, row in enumerate(rows)])
    assert format_episode_rows(key, first, columns) == expected


@settings(max_examples=300, deadline=None)
@given(
    st.integers(1, 9),
    st.integers(1, 6),
    st.lists(st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, 2.0, np.nan, np.inf, -np.inf, 1e-300]), min_size=54),
)
@pytest.mark.slow
def test_greedy_policy_is_numpy_s_formula_bit_for_bit(n, m, pool):
    """The greedy kernel gives the bits of the whole-array formula it replaced: ties, signed zeros, infinities, and a
    row with a NaN all NaN."""
    q = np.array(pool[: n * m]).reshape(n, m)
    with np.errstate(invalid="ignore"):
        best = q == q.max(axis=1, keepdims=True)
        expected = best / best.sum(axis=1, keepdims=True)
    assert greedy_policy(q).tobytes() == expected.tobytes()
