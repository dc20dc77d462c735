"""§3's voting rules as policy-experts' play: majority: the enumerated and factored forms play and weigh alike, the
mistake bounds hold on every round (of random expert sequences and of real runs), and the config refuses what the
rules cannot take."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT, write
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.methods import Setting
from mwurl_cli.methods.majority import MISTAKES, bounds, correct_actions, log_beta
from mwurl_cli.methods.policy_experts import PolicyExpertsParams, build
from mwurl_cli.model.maze import load_maze, parse_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, optimal_values

SMALL = {
    "tiny": load_maze(ROOT / "mazes" / "tiny.txt"),
    "hole3": load_maze(ROOT / "mazes" / "hole3.txt"),
    "corridor": parse_maze("S.G\n"),
}


def _pair(maze, slip, **kw):
    mdp = build_mdp(SMALL[maze], Dynamics(slip=slip), Rewards(step=-1, goal=0, hole=-10))
    made = [
        build(
            mdp, PolicyExpertsParams(play="majority", form=form, **kw), Setting(1.0, 40, 60), np.random.SeedSequence(7)
        )
        for form in ("enumerate", "factored")
    ]
    return mdp, made


@pytest.mark.parametrize("maze", list(SMALL))
@pytest.mark.parametrize("update", ["linear", "halving", "exp"])
@pytest.mark.parametrize("signal", ["q-star", "immediate"])
def test_the_enumerated_and_factored_forms_play_and_weigh_alike(maze, update, signal):
    mdp, (enumerated, factored) = _pair(maze, 0.2, update=update, signal=signal)
    assert (enumerated.form, factored.form) == ("enumerate", "factored")
    for first, count in ((0, 1), (1, 20), (21, 39)):
        a, b = enumerated.run_episodes(first, count), factored.run_episodes(first, count)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])  # the same plays, step for step
        assert enumerated.drain_logs() == factored.drain_logs()
    live, k = enumerated.live, mdp.n_actions
    actions = (np.arange(k ** len(live))[None, :] // k ** np.arange(len(live))[:, None]) % k  # (L, N)
    by_state = factored.log_weights()
    rebuilt = sum(by_state[s, actions[i]] for i, s in enumerate(live))
    w_enumerated, w_factored = (np.exp(x - x.max()) for x in (enumerated.logw, rebuilt))
    np.testing.assert_allclose(w_enumerated / w_enumerated.sum(), w_factored / w_factored.sum(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(enumerated.logw - enumerated.logw.max(), rebuilt - rebuilt.max(), rtol=1e-12)
    np.testing.assert_allclose(enumerated.policy(), factored.policy(), rtol=0, atol=1e-12)


def test_correct_actions_are_the_optimal_or_the_highest_immediate_ones():
    mdp = build_mdp(SMALL["hole3"], Dynamics(), Rewards(step=-1, goal=0, hole=-10))
    q = optimal_values(mdp, 1.0, 40)[1]
    right = correct_actions(mdp, "q-star", Setting(1.0, 40, 1))
    live = ~mdp.terminal
    assert (right[live] == np.isclose(q, q.max(axis=1, keepdims=True), rtol=0, atol=1e-9)[live]).all()
    r = mdp.expected_reward()
    immediate = correct_actions(mdp, "immediate", Setting(1.0, 40, 1))
    assert (immediate[live] == (r == r.max(axis=1, keepdims=True))[live]).all()
    assert right[mdp.terminal].all() and right.any(axis=1).all()


def _weighted_majority(advice, correct, log_b):
    """Plain weighted majority over experts: advice (T, N) options, correct (T, O) bool; ties to the lowest option
    (any tie-breaking: the bounds hold whatever it is). Returns (mistakes M, each expert's m_i)."""
    logw = np.zeros(advice.shape[1])
    mistakes, wrong = 0, np.zeros(advice.shape[1])
    for t in range(advice.shape[0]):
        votes = np.bincount(advice[t], weights=np.exp(logw - logw.max()), minlength=correct.shape[1])
        mistakes += not correct[t, int(np.argmax(votes))]
        bad = ~correct[t, advice[t]]
        wrong += bad
        logw[bad] += log_b
    return mistakes, wrong


@settings(max_examples=60, deadline=None)
@given(
    st.integers(2, 40),
    st.integers(2, 4),
    st.integers(1, 200),
    st.sampled_from([("linear", 0.1), ("linear", 0.5), ("halving", 0.5), ("exp", 0.3)]),
    st.integers(0, 2**32 - 1),
)
def test_the_mistake_bounds_hold_on_every_round_of_any_sequence(n, options, rounds, rule, seed):
    """AHK's M <= 2 (1 + eta) m_i + 2 ln N / eta (factor 1 - eta, eta <= 1/2; halving is eta 1/2) and Littlestone
    and Warmuth's M <= (log2 N + m_i log2(1/beta)) / log2(2 / (1 + beta)), for every expert i, after every round
    of random advice and random correct options (one at least)."""
    rng = np.random.default_rng(seed)
    advice = rng.integers(0, options, size=(rounds, n))
    correct = rng.random((rounds, options)) < 0.5
    correct[np.arange(rounds), rng.integers(0, options, rounds)] = True
    update, eta = rule
    for t in range(1, rounds + 1):
        mistakes, wrong = _weighted_majority(advice[:t], correct[:t], log_beta(update, eta))
        for m_i in wrong:
            ahk, lw, _ = bounds(float(m_i), math.log(n), update, eta)
            assert mistakes <= lw + 1e-9
            assert math.isnan(ahk) or mistakes <= ahk + 1e-9


def test_halving_a_wrong_expert_can_err_more_than_log2_n_times_where_removing_it_cannot():
    """The paper's halving (a wrong expert's weight halved) is weighted majority at beta 1/2: its bound is the two
    above, not the halving algorithm's log2 N (for removing every wrong expert). Three experts, the first always
    right: the other two outvote it, are halved, and tie with it (broken against it): 2 mistakes > log2 3."""
    advice = np.array([[1, 0, 0], [1, 0, 0]])
    correct = np.array([[False, True], [False, True]])
    mistakes, wrong = _weighted_majority(advice, correct, math.log(0.5))
    assert wrong[0] == 0 and mistakes == 2 > math.log2(3)
    assert mistakes <= bounds(0.0, math.log(3), "halving", 0.5)[1]


@settings(max_examples=30, deadline=None)
@given(
    st.sampled_from(list(SMALL)),
    st.sampled_from(["linear", "halving", "exp"]),
    st.sampled_from(["q-star", "immediate"]),
    st.floats(0.0, 0.5),
    st.integers(0, 2**32 - 1),
)
def test_the_bounds_hold_after_every_episode_of_real_runs(maze, update, signal, slip, seed):
    """A real run's mistakes.csv: the mistakes after every episode within every logged bound, log2 N included
    (each state is voted wrong at most once where the correct actions are fixed), the best expert's m* = 0."""
    mdp = build_mdp(SMALL[maze], Dynamics(slip=slip), Rewards(step=-1, goal=0, hole=-10))
    params = PolicyExpertsParams(play="majority", update=update, signal=signal, form="factored")
    agent = build(mdp, params, Setting(1.0, 40, 80), np.random.SeedSequence(seed))
    agent.run_episodes(0, 80)
    rows = MISTAKES.named(agent.drain_logs()[MISTAKES.file])
    assert len(rows) == 80 and all(r["best_mistakes"] == 0 for r in rows)
    for r in rows:
        assert r["mistakes"] <= min(b for b in (r["bound_ahk"], r["bound_lw"], r["log2_n"]) if not math.isnan(b))
    assert rows[-1]["mistakes"] <= len(agent.live)


BASE = f"""\
name: m
mazes: [{ROOT}/mazes/tiny.txt]
episodes: 5
methods:
  policy-experts: PARAMS
"""


@pytest.mark.parametrize(
    "params, words",
    [
        ("{play: majority, update: halving, eta: 0.3}", "its eta is 1/2); eta 0.3 cannot be set"),
        ("{play: majority, update: halving, signal: q-pi}", "play: majority needs a fixed correct action"),
        ("{play: sample, update: halving}", "halving is §3.1's rule for play: majority"),
    ],
)
def test_what_the_rules_cannot_take_is_one_line(tmp_path, params, words):
    result = CliRunner().invoke(app, ["check", str(write(tmp_path / "m.yaml", BASE.replace("PARAMS", params)))])
    assert result.exit_code == 2 and words in result.output and len(result.output.strip().splitlines()) == 1, (
        result.output
    )


def test_halving_with_its_own_eta_given_is_taken(tmp_path):
    """A results folder's resolved config names halving's eta, 0.5: it must read back."""
    config = write(tmp_path / "m.yaml", BASE.replace("PARAMS", "{play: majority, update: halving, eta: 0.5}"))
    assert CliRunner().invoke(app, ["check", str(config)]).exit_code == 0


@pytest.mark.slow
def test_the_section_3_config_runs_and_draws_the_mistakes(tmp_path):
    result = CliRunner().invoke(app, ["compare", str(ROOT / "configs" / "section3.yaml"), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    (run_dir,) = tmp_path.iterdir()
    assert (run_dir / "mistakes.csv").is_file() and (run_dir / "experts.csv").is_file()
    drawn = {p.name for p in (run_dir / "plots").glob("*-mistakes.png")}
    assert len(drawn) == 8, drawn  # two mazes x (weighted majority, halving) x (q-star, immediate)
