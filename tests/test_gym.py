"""Gymnasium both ways: gym: environments read exactly from their P, and mwurl mazes exported as environments.

Every optimum here is checked against a computation written separately in this file, on Gymnasium's own P."""

from __future__ import annotations

import csv
import warnings

import numpy as np
import pytest
from commands import cli, names, refused
from conftest import ROOT, write

from mwurl_cli.face.render import render_episode
from mwurl_cli.methods import REGISTRY
from mwurl_cli.methods.reward_strategies import goal_distances
from mwurl_cli.model.gym_import import check_environments, environments_of, load_gym, parse_source
from mwurl_cli.model.maze import load_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy, greedy_policy, optimal_values
from mwurl_cli.run.task_loop import Pace

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed: pip install -e '.[gym]'")

import mwurl_cli.gym  # noqa: E402, F401 - registers mwurl/Maze-v0

CLIFF = str(ROOT / "mazes" / "cliff.txt")


def gym_model(text: str):
    return load_gym(parse_source(text, "test"))


def independent_optimum(env_id: str, horizon: int, **kwargs) -> float:
    """Backward induction on Gymnasium's own P as listed (duplicates and all): a terminated outcome stops the return
    there; the value averaged over initial_state_distrib."""
    env = gymnasium.make(env_id, **kwargs).unwrapped
    n_s, n_a = env.observation_space.n, env.action_space.n
    v = np.zeros(n_s)
    for _ in range(horizon):
        v = np.array(
            [
                max(sum(p * (r + (0.0 if done else v[t])) for p, t, r, done in env.P[s][a]) for a in range(n_a))
                for s in range(n_s)
            ]
        )
    return float(env.initial_state_distrib @ v)


@pytest.mark.parametrize(
    "text, env_id, kwargs, expected",
    [
        ("gym:FrozenLake8x8-v1", "FrozenLake8x8-v1", {}, 0.913220),
        ("gym:FrozenLake-v1?map_name=8x8&is_slippery=true", "FrozenLake-v1", {"map_name": "8x8"}, 0.913220),
        ("gym:CliffWalking-v1", "CliffWalking-v1", {}, -13.0),
        ("gym:CliffWalkingSlippery-v1", "CliffWalkingSlippery-v1", {}, None),
        ("gym:Taxi-v4", "Taxi-v4", {}, 7.93),
        ("gym:Taxi-v4?is_rainy=true", "Taxi-v4", {"is_rainy": True}, None),
    ],
)
@pytest.mark.slow
def test_imported_optimum_equals_a_separate_computation_on_gymnasiums_p(text, env_id, kwargs, expected):
    mdp = gym_model(text)
    ours = mdp.from_start(optimal_values(mdp, 1.0, 200)[0])
    theirs = independent_optimum(env_id, 200, **kwargs)
    assert ours == pytest.approx(theirs, abs=1e-9)
    if expected is not None:
        assert round(ours, 6) == expected


def test_frozenlake_from_gymnasium_equals_mwurls_own_maze():
    mdp = gym_model("gym:FrozenLake8x8-v1")
    ours = build_mdp(load_maze(ROOT / "mazes" / "frozenlake8.txt"), Dynamics(slip=2 / 3), Rewards(0, 1, 0))
    a, b = (m.from_start(optimal_values(m, 1.0, 200)[0]) for m in (mdp, ours))
    assert a == pytest.approx(b, abs=1e-12) and round(a, 6) == 0.913220


def test_the_traps_of_p_are_handled():
    lake = gym_model("gym:FrozenLake8x8-v1")
    # 64 cells less 10 holes and the goal (entered only by terminated outcomes) plus the goal and failed ends
    assert lake.n_states == 55 and lake.terminal.sum() == 2 and lake.goal.sum() == 1
    # P[0][0] lists state 0 twice (a slip into the border each way): merged into one outcome of 2/3
    assert sorted(lake.prob[0, 0][lake.prob[0, 0] > 0]) == pytest.approx([1 / 3, 2 / 3])
    np.testing.assert_allclose(lake.prob.sum(axis=2), 1.0, atol=1e-12)
    # the ends are absorbing, with reward 0, whatever Gymnasium lists after a terminated transition
    for end in np.flatnonzero(lake.terminal):
        assert (lake.next_state[end][lake.prob[end] > 0] == end).all() and not lake.reward[end].any()
    cliff = gym_model("gym:CliffWalking-v1")
    assert cliff.n_states == 48 - 10 - 1 + 1  # the cliff cells no one occupies are dropped; one end (the goal)
    assert (cliff.cells[~cliff.terminal][:, 0] < 3).sum() == 36 and cliff.maze.rows[3] == "SCCCCCCCCCCG"
    taxi = gym_model("gym:Taxi-v4")
    assert len(taxi.start_states) == 300 and taxi.start_prob.sum() == pytest.approx(1.0)
    assert taxi.n_actions == 6 and taxi.actions[4:] == ("pickup", "dropoff") and taxi.maze is None
    rainy = gym_model("gym:Taxi-v4?is_rainy=true")
    assert rainy.prob.shape[2] == 3  # any number of outcomes per state-action


def test_taxis_episodes_start_from_its_distribution():
    """A learner's episodes start where initial_state_distrib says: every start state, about equally often."""
    taxi = gym_model("gym:Taxi-v4")
    from mwurl_cli.methods.base import model_of
    from mwurl_cli.model.arrays import seed_state
    from mwurl_cli.model.kernels import first_state

    model, rng = model_of(taxi), seed_state(np.random.SeedSequence(3))
    drawn = np.array([first_state(model, rng) for _ in range(30_000)])
    counts = np.bincount(drawn, minlength=taxi.n_states)[taxi.start_states]
    assert set(np.unique(drawn)) == set(taxi.start_states) and counts.min() > 50 and counts.max() < 160


def test_progress_and_safety_are_defined_on_the_model():
    cliff = gym_model("gym:CliffWalking-v1")
    d = goal_distances(cliff)
    assert d[cliff.start] == 13 and d[cliff.goal][0] == 0 and np.isfinite(d).all()
    lake = gym_model("gym:FrozenLake8x8-v1")
    assert goal_distances(lake)[lake.start] == 14


def test_a_resume_refuses_a_model_gymnasium_now_reads_differently(tmp_path):
    mdp = gym_model("gym:CliffWalking-v1")
    recorded = environments_of([mdp])
    check_environments(tmp_path, recorded, environments_of([mdp]))
    changed = {k: {**v, "model": "0" * 64} for k, v in recorded.items()}
    with pytest.raises(Exception, match="not the model this run started on"):
        check_environments(tmp_path, changed, environments_of([mdp]))


def test_a_session_shows_a_gym_episode_as_its_path():
    taxi = gym_model("gym:Taxi-v4")
    s = int(taxi.start_states[0])
    trace = np.array([[s, 1, 0], [int(taxi.next_state[s, 1, 0]), 0, 0]])
    shown = render_episode(taxi, trace, 80).plain
    assert "north" in shown and "south" in shown and "taxi" in shown


GYM_RUN = """\
name: gym
mazes: [{maze}]
episodes: 40
seeds: 1
eval_every: 20
methods:
{methods}
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "maze, optimal",
    [("gym:FrozenLake8x8-v1", "0.913220"), ("gym:CliffWalking-v1", "-13.000000"), ("gym:Taxi-v4", "7.930000")],
)
def test_every_method_runs_on_a_gym_environment_through_the_cli(tmp_path, maze, optimal):
    params = {"policy-experts": "{update: exp}"}  # the linear update enumerates policies: too many here
    undiscounted = [name for name in REGISTRY if name != "mirror-descent"]  # mirror descent needs gamma < 1
    methods = "\n".join(f"  {name}: {params.get(name, '{}')}" for name in undiscounted)
    config = write(tmp_path / "gym.yaml", GYM_RUN.format(maze=maze, methods=methods))
    out = cli("run", config, "--out", tmp_path / "results")
    assert out.exit_code == 0, out.output
    (folder,) = (tmp_path / "results").iterdir()
    with open(folder / "evals.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["method"] for r in rows} == set(undiscounted)
    assert {f"{float(r['optimal']):.6f}" for r in rows} == {optimal}
    assert "max_steps: 200" in (folder / "config.yaml").read_text()  # the registered time limit (or mwurl's 200)
    assert "environments" in (folder / "manifest.json").read_text()
    compared = cli("compare", folder)
    assert compared.exit_code == 0, compared.output
    assert (folder / "plots" / f"{rows[0]['maze']}-policies.png").is_file()
    checked = cli("check", folder)
    assert checked.exit_code == 0, checked.output


@pytest.mark.parametrize("maze", ["gym:FrozenLake8x8-v1", "gym:CliffWalking-v1", "gym:Taxi-v4"])
def test_mirror_descent_runs_on_a_gym_environment_and_refuses_gamma_one(tmp_path, maze):
    methods = "  mirror-descent: {}"
    refused = cli("check", write(tmp_path / "one.yaml", GYM_RUN.format(maze=maze, methods=methods)))
    assert refused.exit_code == 2
    assert refused.output.strip() == (
        f"error: {tmp_path / 'one.yaml'}: gamma: is 1; mirror-descent needs gamma < 1 (its exact values and "
        "Theorem 16's bound are discounted)"
    )  # the config's gamma is named (it is not in the file: the default), not the maze
    config = write(tmp_path / "md.yaml", "gamma: 0.95\n" + GYM_RUN.format(maze=maze, methods=methods))
    out = cli("run", config, "--out", tmp_path / "results")
    assert out.exit_code == 0, out.output
    (folder,) = (tmp_path / "results").iterdir()
    with open(folder / "mirror.csv") as f:
        gaps = [float(r["gap"]) for r in csv.DictReader(f)]
    assert len(gaps) == 40 and all(g >= -1e-9 for g in gaps) and gaps[-1] <= gaps[0]


def test_check_and_show_take_gym_entries(tmp_path):
    config = write(tmp_path / "g.yaml", GYM_RUN.format(maze="gym:Taxi-v4", methods="  q-learning: {}"))
    out = cli("check", config)
    assert out.exit_code == 0 and "Taxi-v4 (401 states)" in out.output, out.output
    shown = cli("show", "gym:CliffWalking-v1", "--values")
    assert shown.exit_code == 0 and "optimal value from the start -13" in shown.output
    shown = cli("show", "gym:Taxi-v4", "--values")
    assert shown.exit_code == 0 and "optimal value from the start 7.93" in shown.output and "pickup" in shown.output


class NoModel(gymnasium.Env):
    observation_space = gymnasium.spaces.Discrete(3)
    action_space = gymnasium.spaces.Discrete(2)


gymnasium.register("mwurltest/NoModel-v0", entry_point=NoModel)


@pytest.mark.parametrize(
    "entry, words",
    [
        ("gym:Taxi-v3", ("has no Taxi-v3", "use gym:Taxi-v4")),
        ("gym:NoSuchThing-v0", ("no environment 'NoSuchThing-v0'",)),
        ("gym:FrozenLake-v1?bogus=1", ("takes no keyword 'bogus'", "is_slippery")),
        ("gym:FrozenLake-v1?map_name", ("'map_name' is not key=value",)),
        ("gym:Blackjack-v1", ("not Discrete(n)",)),
        ("gym:mwurltest/NoModel-v0", ("no transition table P", "needs a known model")),
        ("gym:", ("names no environment",)),
    ],
)
def test_bad_gym_entries_get_one_line(tmp_path, entry, words):
    config = write(tmp_path / "g.yaml", GYM_RUN.format(maze=f"'{entry}'", methods="  q-learning: {}"))
    assert names(refused(cli("check", config)), *words)


def test_time_limits_that_differ_need_max_steps(tmp_path):
    both = "gym:FrozenLake-v1, gym:FrozenLake8x8-v1"
    config = write(tmp_path / "g.yaml", GYM_RUN.format(maze=both, methods="  q-learning: {}"))
    refused(cli("check", config), "time limits differ", "set max_steps")
    fixed = write(tmp_path / "h.yaml", GYM_RUN.format(maze=both, methods="  q-learning: {}") + "max_steps: 150\n")
    assert cli("check", fixed).exit_code == 0


def test_without_gymnasium_a_gym_entry_says_what_to_install(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "gymnasium", None)
    config = write(tmp_path / "g.yaml", GYM_RUN.format(maze="gym:Taxi-v4", methods="  q-learning: {}"))
    assert names(refused(cli("check", config)), "pip install 'mwurl[gym]'")


# Export: mwurl mazes as Gymnasium environments


@pytest.mark.parametrize("slip", [0.0, 0.2])
def test_exported_maze_passes_check_env_without_a_warning(slip):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("mwurl/Maze-v0", maze=CLIFF, slip=slip)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)  # as Gymnasium asks: on the wrapped one it warns that it is wrapped


@pytest.mark.parametrize("slip", [0.0, 0.2])
def test_exported_p_imports_back_to_the_same_optimum(slip):
    back = gym_model(f"gym:mwurl/Maze-v0?maze={CLIFF}&slip={slip}")
    own = build_mdp(load_maze(CLIFF), Dynamics(slip=slip))
    a, b = (m.from_start(optimal_values(m, 1.0, 200)[0]) for m in (back, own))
    assert a == pytest.approx(b, abs=1e-9)
    assert back.maze.rows == own.maze.rows and back.actions == own.actions


def test_exported_environment_steps_as_its_model():
    env = gymnasium.make("mwurl/Maze-v0", maze=CLIFF, slip=0.2, max_episode_steps=7, render_mode="rgb_array")
    first = env.reset(seed=5)
    trail = [env.step(1) for _ in range(7)]
    assert env.reset(seed=5) == first and [env.step(1) for _ in range(7)] == trail  # reset(seed) determinism
    assert trail[-1][3] is True and not any(t[3] for t in trail[:-1])  # truncated at max_episode_steps
    u = env.unwrapped
    assert trail[0][0] in {nxt for p, nxt, _, _ in u.P[u.mdp.start][1] if p > 0}
    image = env.render()
    assert image.dtype == np.uint8 and image.shape == (4 * 16, 12 * 16, 3)
    text = gymnasium.make("mwurl/Maze-v0", maze=CLIFF, render_mode="ansi")
    text.reset(seed=0)
    assert "@" in text.render()


@pytest.mark.slow
def test_the_gymnasium_tutorial_q_learning_loop_reaches_mwurls_optimum():
    """The loop of Gymnasium's Q-learning tutorial (epsilon-greedy with linear decay, the TD update with the
    terminated flag), on the exported cliff walk; its greedy policy, evaluated exactly, is optimal."""
    env = gymnasium.make("mwurl/Maze-v0", maze=CLIFF, rewards={"step": -1, "goal": -1})  # Sutton & Barto's
    env.action_space.seed(0)
    rng = np.random.default_rng(0)
    q = np.zeros((env.observation_space.n, env.action_space.n))
    lr, discount, epsilon, decay, final = 0.5, 0.95, 1.0, 1.0 / 250, 0.05
    for episode in range(500):
        obs, info = env.reset(seed=episode)
        done = False
        while not done:
            action = env.action_space.sample() if rng.random() < epsilon else int(np.argmax(q[obs]))
            nxt, reward, terminated, truncated, info = env.step(action)
            future = (not terminated) * np.max(q[nxt])
            q[obs, action] += lr * (reward + discount * future - q[obs, action])
            done, obs = terminated or truncated, nxt
        epsilon = max(final, epsilon - decay)
    mdp = env.unwrapped.mdp
    best = mdp.from_start(optimal_values(mdp, 1.0, 200)[0])
    learnt = evaluate_policy(mdp, greedy_policy(q), 1.0, 200).value
    assert best == -13 and learnt == best


def test_dynamics_and_rewards_set_for_gym_environments_alone_are_flagged(tmp_path):
    text = GYM_RUN.format(maze="gym:CliffWalking-v1", methods="  q-learning: {}") + "rewards: {step: -2}\n"
    out = cli("check", write(tmp_path / "g.yaml", text))
    assert out.exit_code == 0 and "warning:" in out.output and "rewards applies to maze files" in out.output


RESUMED = """\
name: taxi
mazes: [gym:Taxi-v4, gym:FrozenLake8x8-v1]
episodes: 1500
seeds: 2
eval_every: 100
methods:
  q-learning: {alpha: 0.5}
  reward-experts: {feedback_every: 20}
"""


@pytest.mark.slow
@pytest.mark.parametrize("period", [None, 0.0])  # the default checkpoint period, and one after every chunk
def test_an_interrupted_gym_run_resumes_to_the_same_rows(tmp_path, monkeypatch, period):
    from mwurl_cli.config.load import load_config
    from mwurl_cli.run.runner import Interrupted, RunOptions, resume_experiment, run_experiment

    config = load_config(write(tmp_path / "taxi.yaml", RESUMED))
    ref = run_experiment(config, tmp_path / "ref", RunOptions(jobs=1)).run_dir
    pace = Pace() if period is None else Pace(checkpoint_seconds=period)
    seen = [0]

    def stop_after(task, kind, n):
        seen[0] += n
        if seen[0] > 2500:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(config, tmp_path / "cut", RunOptions(jobs=1, progress=stop_after, pace=pace))
    resume_experiment(e.value.run_dir, RunOptions(jobs=1))
    for name in ("episodes.csv", "evals.csv", "feedback.csv", "policies.csv", "policy-table.csv", "config.yaml"):
        assert (e.value.run_dir / name).read_bytes() == (ref / name).read_bytes(), name
