"""Every registered method: learns at fixed seeds, reproduces its rows, runs without JIT, and runs from its config."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from folders import finished
from typer.testing import CliRunner

from mwurl_cli.cli import app
from mwurl_cli.methods import REGISTRY, Setting
from mwurl_cli.model.maze import load_maze
from mwurl_cli.model.mdp import Rewards, build_mdp, evaluate_policy, optimal_values, uniform_policy

#: Parameters with which each method must learn the 5x5 room (step -1, 100-step horizon) in 300 episodes.
LEARNING = {
    "q-learning": {"alpha": 0.5},
    "sarsa": {"alpha": 0.5},
    "expected-sarsa": {"alpha": 0.5},
    "actor-critic": {},
    "policy-experts": {"update": "exp", "signal": "q-star", "eta": 0.3},
    "grid-experts": {"eta": 0.1, "n": 5},
    "reward-experts": {"strategies": (("task", 1.0), ("progress", 1.0)), "feedback_every": 20},
    "mirror-descent": {"eta": 0.5},
}
#: The discount each learns with: 1 (the room's episodes end), but where a method's theory needs gamma < 1.
GAMMA = {"mirror-descent": 0.95}
OPEN5 = build_mdp(load_maze(ROOT / "mazes" / "open5.txt"), rewards=Rewards(step=-1, goal=0))


def test_every_method_brings_every_part():
    """A method added to the registry comes whole: a learning case here, a summary, a documented and checked field
    for every parameter, a colour of its own (a hex colour no other method has), and its name in docs/methods.md
    and the README."""
    import dataclasses

    assert set(LEARNING) == set(REGISTRY)
    docs, readme = (ROOT / "docs" / "methods.md").read_text(), (ROOT / "README.md").read_text()
    colours = [spec.colour for spec in REGISTRY.values()]
    assert len(set(c.lower() for c in colours)) == len(colours), colours
    for name, spec in REGISTRY.items():
        assert spec.name == name and spec.summary.strip(), name
        assert len(spec.colour) == 7 and spec.colour[0] == "#" and int(spec.colour[1:], 16) >= 0, name
        for f in dataclasses.fields(spec.params):
            assert f.metadata.get("doc", "").strip() and "check" in f.metadata, (name, f.name)
        assert f"`{name}`" in docs and name in readme, name


def test_figures_draw_each_method_in_its_own_colour():
    from mwurl_cli.figures import style

    style.use_palette({spec.name: spec.colour for spec in REGISTRY.values()})
    for i, (name, spec) in enumerate(REGISTRY.items()):
        assert style.look(name) == style.Look(spec.colour, "-", style.MARKERS[i])  # a marker each, too
        assert style.look(f"{name}@a").colour == spec.colour != style.look("no-such-method").colour
        assert style.look(f"{name}@a").marker == style.MARKERS[i]


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_learns_the_open_room(name):
    """Closes at least 75% of the exact gap between the uniform random policy (-69.9) and the optimum (-7)."""
    spec = REGISTRY[name]
    lo = evaluate_policy(OPEN5, uniform_policy(OPEN5), 1.0, 100).value
    best = optimal_values(OPEN5, 1.0, 100)[0][OPEN5.start]
    for seed in (0, 1):
        method = spec.build(
            OPEN5,
            spec.params(**LEARNING[name]),
            Setting(GAMMA.get(name, 1.0), 100, 300),
            np.random.SeedSequence([seed, 0]),
        )
        method.run_episodes(0, 300)
        value = evaluate_policy(OPEN5, method.policy(), 1.0, 100).value
        assert value >= lo + 0.75 * (best - lo), (name, seed, value)


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_same_seed_same_rows(name):
    spec = REGISTRY[name]
    outs = []
    for _ in range(2):
        method = spec.build(
            OPEN5, spec.params(**LEARNING[name]), Setting(GAMMA.get(name, 1.0), 100, 40), np.random.SeedSequence([9, 2])
        )
        outs.append((method.run_episodes(0, 40), method.policy(), method.drain_logs()))
    for key in outs[0][0]:
        np.testing.assert_array_equal(outs[0][0][key], outs[1][0][key])
    np.testing.assert_array_equal(outs[0][1], outs[1][1])
    assert outs[0][2] == outs[1][2]


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_rows_do_not_depend_on_how_a_run_is_cut_into_calls(name):
    """One call of 40 episodes, or calls of 1, 2, 3, ... episodes (as the runner cuts a long stretch): the same."""
    spec = REGISTRY[name]
    results = []
    for cuts in ([40], [1, 2, 3, 4, 5, 6, 7, 12]):
        method = spec.build(
            OPEN5, spec.params(**LEARNING[name]), Setting(GAMMA.get(name, 1.0), 100, 40), np.random.SeedSequence([4, 1])
        )
        outs, logs, first = [], {}, 0
        for count in cuts:
            outs.append(method.run_episodes(first, count))
            first += count
            for file, rows in method.drain_logs().items():
                logs.setdefault(file, []).extend(rows)
        results.append(({k: np.concatenate([o[k] for o in outs]) for k in outs[0]}, method.policy(), logs))
    (one, pol1, logs1), (many, pol2, logs2) = results
    for key in one:
        np.testing.assert_array_equal(one[key], many[key], err_msg=key)
    np.testing.assert_array_equal(pol1, pol2)
    assert logs1 == logs2


SCRIPT = """
import json, sys, numpy as np
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import Dynamics, build_mdp
from mwurl_cli.methods import REGISTRY, Setting
mdp = build_mdp(parse_maze("S.H\\n..G\\n"), Dynamics(slip=0.2))
result = {}
for name, spec in REGISTRY.items():
    m = spec.build(mdp, spec.params(), Setting(0.9, 20, 20), np.random.SeedSequence([5, 1]))
    out = m.run_episodes(0, 20)
    result[name] = {k: v.tolist() for k, v in out.items()} | {"policy": m.policy().tolist()}
print(json.dumps(result))
"""


@pytest.mark.slow
def test_every_kernel_runs_without_jit_and_gives_the_same_numbers():
    def run(disable: str) -> dict:
        env = {**os.environ, "NUMBA_DISABLE_JIT": disable}
        done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    jit, plain = run("0"), run("1")
    assert set(jit) == set(REGISTRY)
    for name in jit:
        for key in jit[name]:
            np.testing.assert_allclose(plain[name][key], jit[name][key], rtol=0, atol=1e-12, err_msg=f"{name} {key}")


@pytest.mark.slow
@pytest.mark.parametrize(
    "config",
    sorted(str(p.relative_to(ROOT / "configs")) for p in (ROOT / "configs").glob("*.yaml"))
    + sorted(str(p.relative_to(ROOT / "configs")) for p in (ROOT / "configs" / "suites").glob("*.yaml")),
)
def test_every_bundled_config_runs_through_the_cli(config, tmp_path):
    args = ["--feedback", "oracle"] if config == "human-feedback.yaml" else []  # no person in CI
    episodes = "20" if config.startswith("suites/") else "60"  # a suite: its 50 mazes, fewer episodes each
    result = CliRunner().invoke(
        app,
        ["run", str(ROOT / "configs" / config), "--out", str(tmp_path), "--seeds", "2", "--episodes", episodes, *args],
    )
    assert result.exit_code == 0, result.output
    run_dir = next(tmp_path.iterdir())
    rows = list(csv.DictReader(open(run_dir / "summary.csv")))
    tested = "test_seeds: 5" in (ROOT / "configs" / config).read_text()  # a sweep's summary: its test runs
    assert rows and all(row["seeds"] == ("5" if tested else "2") for row in rows)


def test_every_method_into_one_results_folder(tmp_path):
    """Every registered method, with the parameters it learns with, side by side in one folder (gamma < 1, which
    mirror-descent needs)."""
    methods = "".join(f"  {name}: {json.dumps(params)}\n" for name, params in LEARNING.items())
    config = tmp_path / "every.yaml"
    config.write_text(
        f"name: every\nmazes: [{ROOT / 'mazes' / 'tiny.txt'}, {ROOT / 'mazes' / 'open5.txt'}]\n"
        f"rewards: {{step: -1, goal: 0, hole: -10}}\ngamma: 0.99\nepisodes: 40\nmax_steps: 50\nseeds: 2\n"
        f"methods:\n{methods}"
    )
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    (run_dir,) = list((tmp_path / "out").iterdir())
    rows = list(csv.DictReader(open(run_dir / "summary.csv")))
    assert {r["method"] for r in rows} == set(REGISTRY) and len(rows) == 2 * len(REGISTRY)
    for extra in ("experts.csv", "feedback.csv", "diagnostics.csv", "mirror.csv"):
        assert (run_dir / extra).stat().st_size > 0
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(finished(run_dir)) == 2 * 2 * len(REGISTRY)


def test_methods_lists_every_method_and_parameter():
    out = CliRunner().invoke(app, ["methods"], env={"COLUMNS": "200"}).output
    for name, spec in REGISTRY.items():
        assert name in out
        for field in spec.params.__dataclass_fields__:
            assert field in out, field
