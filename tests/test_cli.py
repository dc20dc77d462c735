"""The command line as a user runs it: exit codes, messages, and the README's main job."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import pytest
from commands import cli, names, refused
from conftest import ROOT, mwurl_command, write
from typer.testing import CliRunner

from mwurl_cli import __version__

runner = CliRunner()


def test_help_names_the_extras_with_their_brackets():
    """Help text is rich markup: an extra's name in brackets must be escaped to be shown."""
    assert "'mwurl[dask]'" in cli("run", "--help").output
    shown = cli("export", "--help").output
    assert "'mwurl[parquet]'" in shown and "'mwurl[tensorboard]'" in shown


def test_version_and_help():
    assert cli("--version").output.strip() == f"mwurl {__version__}"
    out = cli("run", "--help").output
    assert "--set" in out and "--jobs" in out and "--method" in out


def test_run_prints_summary_and_writes_results(small_config, tmp_path):
    result = cli("run", small_config, "--out", tmp_path / "res", "--jobs", "1", "--episodes", "30")
    assert result.exit_code == 0, result.output
    assert "q-learning" in result.output and "open5" in result.output
    run_dir = next((tmp_path / "res").iterdir())
    summary = list(csv.DictReader(open(run_dir / "summary.csv")))
    assert summary[0]["episodes"] == "30" and summary[0]["seeds"] == "3"
    assert f"results: {run_dir}" in result.output


def test_run_with_method_and_maze_options(small_config, tmp_path):
    result = cli(
        "run",
        small_config,
        "--out",
        tmp_path,
        "--jobs",
        "1",
        "--method",
        "q-learning",
        "--maze",
        ROOT / "mazes" / "tiny.txt",
        "--seeds",
        "1",
    )
    assert result.exit_code == 0, result.output
    assert "tiny" in result.output and "open5" not in result.output


def test_check_show_methods(small_config):
    out = cli("check", small_config)
    assert out.exit_code == 0 and out.output.startswith("ok: ") and "3 seed(s)" in out.output
    shown = cli("show", ROOT / "mazes" / "maze10.txt")
    assert shown.exit_code == 0 and "10x10" in shown.output
    values = cli("show", ROOT / "mazes" / "cliff.txt", "--values", "--config", ROOT / "configs" / "cliff.yaml")
    assert values.exit_code == 0 and "optimal value from the start -13" in values.output
    listing = cli("methods")
    assert listing.exit_code == 0 and "q-learning" in listing.output and "epsilon_final" in listing.output


@pytest.mark.parametrize(
    "maze, words",
    [
        ("S.X\n..G\n", ":1:3: unknown cell 'X'"),
        ("S..\n.G\n", ":2:3: ragged row"),
        ("", "empty"),
        ("S..\n.SG\n", ":2:2: a second start"),
        ("S..\n...\n", "no goal cell"),
        ("S#.\n##G\n", ":1:1: no goal is reachable"),
        ("S.\tG\n", ":1:3: a tab"),
    ],
)
def test_bad_maze_through_the_cli(tmp_path, maze, words):
    path = write(tmp_path / "bad.txt", maze)
    refused(cli("show", path), str(path), words)
    config = write(tmp_path / "c.yaml", f"mazes: [{path}]\nmethods: {{q-learning: {{}}}}\n")
    refused(cli("run", config, "--out", tmp_path / "res"), str(path), words)
    assert not (tmp_path / "res").exists() or not any((tmp_path / "res").iterdir())


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "gamma=1.5"], "--set gamma=1.5: gamma must be a number in [0, 1]"),
        (["--set", "methods.q-learning.epsilon=2"], "methods.q-learning.epsilon must be a number in [0, 1]"),
        (["--set", "gamma"], "--set gamma: expected KEY=VALUE"),
        (["--set", "dynamics.slip=1"], "dynamics.slip must be a number in [0, 1)"),
        (["--method", "grid-expert"], "--method grid-expert: unknown method"),
        (["--seeds", "0"], "--seeds: seeds must be a count from 1 to 100000"),
        (["--episodes", "0"], "--episodes: episodes must be an integer in [1, 1e+08]"),
        (["--maze", "nowhere.txt"], "maze file 'nowhere.txt' not found"),
        (["--jobs", "0"], "--jobs 0: must be at least 1"),
    ],
)
def test_bad_options_through_the_cli(small_config, tmp_path, args, words):
    assert names(refused(cli("run", small_config, "--out", tmp_path, *args)), words)


@pytest.mark.parametrize(
    "text, words",
    [
        ("name: [x\n", ":2:1: YAML syntax error"),
        ("", "the config is empty"),
        ("- 1\n", ":1:1: the config must be a mapping"),
        (
            f"mazes: [{ROOT}/mazes/open5.txt]\nmethods: {{q-learning: {{alpah: 1}}}}\n",
            ":2:24: unknown key 'methods.q-learning.alpah'; did you mean 'alpha'?",
        ),
        (
            f"mazes: [{ROOT}/mazes/open5.txt]\ngamma: -1\nmethods: {{q-learning: }}\n",
            ":2:8: gamma must be a number in [0, 1]",
        ),
    ],
)
def test_bad_config_through_the_cli(tmp_path, text, words):
    path = write(tmp_path / "c.yaml", text)
    for command in ("run", "check"):
        assert names(refused(cli(command, path, *(["--out", tmp_path] if command == "run" else []))), str(path), words)


TINY = f"{ROOT}/mazes/tiny.txt"


@pytest.mark.parametrize(
    "methods, words",
    [
        ("{grid-experts: {eta: 1}}", ":2:31: methods.grid-experts.eta must be a number in (0, 1); got 1"),
        ("{policy-experts: {eta: 0}}", ":2:33: methods.policy-experts.eta must be a number in (0, 1) or null; got 0"),
        ("{q-learning: [1, 2]}", ":2:23: methods.q-learning must be a mapping of keys"),
        ("[q-learning]", ":2:10: methods must map at least one method name"),
        (
            "{reward-experts: {strategies: {task: 1, speed: 2}}}",
            "methods.reward-experts.strategies names unknown strategy 'speed'",
        ),
        ("{reward-experts: {strategies: {task: one}}}", "scale of 'task' must be a number"),
        (
            "{reward-experts: {feedback: telepathy}}",
            "methods.reward-experts.feedback must be one of oracle | replay | human; got 'telepathy'",
        ),
        ("{reward-experts: {feedback: replay}}", "feedback: replay needs replay_file"),
        ("{reward-experts: {feedback: replay, replay_file: nowhere.txt}}", "nowhere.txt: no such replay file"),
        ("{reward-experts: {init_weights: [1, 2]}}", "init_weights lists 2 weights for 3 strategies"),
        ("{actor-critic: {critic: w}}", "methods.actor-critic.critic must be one of v | q; got 'w'"),
    ],
)
def test_bad_method_settings_through_the_cli(tmp_path, methods, words):
    config = write(tmp_path / "c.yaml", f"mazes: [{TINY}]\nmethods: {methods}\n")
    refused(cli("run", config, "--out", tmp_path / "res"), words)
    assert not (tmp_path / "res").exists()


@pytest.mark.parametrize(
    "ratings, words",
    [
        ("0.5\nabc\n", "r.txt:2: 'abc' is not a number; a rating is a number in [-1, 1] or s to skip"),
        ("0.5\n1.5\n", "r.txt:2: '1.5' is not in [-1, 1]"),
        ("0.5\n0.1\n", "r.txt: holds 2 ratings for tiny, but the run has 5 rounds"),
    ],
)
def test_bad_replay_files_through_the_cli(tmp_path, ratings, words):
    replay = write(tmp_path / "r.txt", ratings)
    config = write(
        tmp_path / "c.yaml",
        f"mazes: [{TINY}]\nepisodes: 50\nmethods: {{reward-experts: "
        f"{{feedback: replay, replay_file: {replay}, feedback_every: 10}}}}\n",
    )
    assert names(refused(cli("run", config, "--out", tmp_path / "res")), words)


def test_bad_maze_files_and_output_through_the_cli(tmp_path):
    (tmp_path / "bin.txt").write_bytes(b"S\x00G\n")
    (tmp_path / "latin.txt").write_bytes(b"S.G\n\xe9..\n")
    (tmp_path / "adir").mkdir()
    for name, words, shown in [
        ("bin.txt", "is a binary file", "is a binary file"),
        ("latin.txt", "latin.txt:2:1: not UTF-8", "latin.txt:2:1: not UTF-8"),
        ("adir", "holds no maze file (*.txt)", "is a directory"),  # a folder in a config: the maze files in it
    ]:
        config = write(tmp_path / f"{name}.yaml", f"mazes: [{tmp_path / name}]\nmethods: {{q-learning: {{}}}}\n")
        assert names(refused(cli("run", config, "--out", tmp_path / "res")), words)
        assert names(refused(cli("show", tmp_path / name)), shown)
    blocker = write(tmp_path / "file", "")
    config = write(tmp_path / "ok.yaml", f"mazes: [{TINY}]\nmethods: {{q-learning: {{}}}}\n")
    assert names(refused(cli("run", config, "--out", blocker / "sub")), "cannot create the results folder")


def test_maze_too_large_for_enumerated_policy_experts(tmp_path):
    config = write(
        tmp_path / "c.yaml", f"mazes: [{ROOT}/mazes/maze10.txt]\nmethods: {{policy-experts: {{update: linear}}}}\n"
    )
    for command in ("run", "check"):
        assert names(refused(cli(command, config)), "maze10.txt: maze10 has", "4^", "update: exp")


def test_eta_above_one_half_warns_for_the_linear_rule_only(tmp_path):
    config = write(tmp_path / "c.yaml", f"mazes: [{ROOT}/mazes/tiny.txt]\nmethods: {{grid-experts: {{eta: 0.7}}}}\n")
    result = cli("check", config)
    assert result.exit_code == 0 and "warning: " in result.output and "eta = 0.7 is above 1/2" in result.output
    exp = write(
        tmp_path / "e.yaml", f"mazes: [{ROOT}/mazes/tiny.txt]\nmethods: {{grid-experts: {{eta: 0.7, update: exp}}}}\n"
    )
    assert "warning" not in cli("check", exp).output


@pytest.mark.parametrize(
    "settings, warned",
    [
        ("rewards: {step: 0, goal: 1}\n", True),
        ("rewards: {step: 0, goal: 1}\ngamma: 0.99\n", False),
        ("rewards: {step: -1, goal: 0}\n", False),
    ],
)
def test_gamma_one_without_a_step_cost_warns_in_check_and_run(tmp_path, settings, warned):
    config = write(
        tmp_path / "c.yaml", f"mazes: [{ROOT}/mazes/open5.txt]\nepisodes: 5\n{settings}methods: {{q-learning: {{}}}}\n"
    )
    for args in (["check", config], ["run", config, "--out", tmp_path / "out"]):
        result = cli(*args)
        assert result.exit_code == 0, result.output
        assert ("gamma = 1 with no cost per step" in result.output) == warned, result.output


def test_missing_files_through_the_cli(tmp_path):
    assert names(refused(cli("run", tmp_path / "none.yaml")), "no such config file")
    assert names(refused(cli("check", tmp_path)), "not a results folder (no manifest.json)")
    assert names(refused(cli("show", tmp_path / "none.txt")), "no such maze file")


def test_help_imports_neither_numba_nor_matplotlib():
    code = (
        "import sys\nfrom mwurl_cli.cli import app\nsys.argv = ['mwurl', '--help']\n"
        "try:\n    app()\nexcept SystemExit:\n"
        "    pass\nprint('heavy:', sorted(m for m in ('numba', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "heavy: []" in out


@pytest.mark.slow
def test_quickstart_through_the_installed_command(tmp_path):
    """The README's main job as a user types it: every method compared; Q-learning's last gap is below 10% of its
    first, and the figures are written."""
    done = subprocess.run(
        [*mwurl_command(), "compare", "configs/quickstart.yaml", "--out", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "COLUMNS": "120"},
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    run_dir = next(tmp_path.iterdir())
    rows = {r["method"]: r for r in csv.DictReader(open(run_dir / "summary.csv"))}
    assert float(rows["q-learning"]["gap_vs_first"]) < 0.10
    assert set(rows) >= {"q-learning", "actor-critic", "policy-experts", "grid-experts", "reward-experts"}
    assert (run_dir / "plots" / "maze10-learning.png").is_file()
    assert "q-learning" in done.stdout and "maze10" in done.stdout and "figure: " in done.stdout


@pytest.mark.slow
@pytest.mark.parametrize("columns", [80, 120])
def test_the_summary_table_is_readable_in_a_terminal_of_any_width(tmp_path, columns):
    """In a real terminal: the columns that fit, most important first, never a cut number, and where the rest is."""
    import re

    import pexpect

    config = write(
        tmp_path / "c.yaml",
        f"name: t\nmazes: [{ROOT}/mazes/open5.txt]\nepisodes: 40\nseeds: 3\n"
        "methods:\n  q-learning: {}\n  policy-experts@exp: {update: exp}\n",
    )
    cmd = mwurl_command()
    env = {**os.environ, "COLUMNS": str(columns), "LINES": "40", "TERM": "xterm"}
    runs = {}
    for wide in (False, True):
        child = pexpect.spawn(
            cmd[0],
            [*cmd[1:], "run", str(config), "--out", str(tmp_path / "out"), *(["--wide"] if wide else [])],
            env=env,
            encoding="utf-8",
            timeout=120,
            dimensions=(40, columns),
        )
        child.expect(pexpect.EOF)
        child.close()
        assert child.exitstatus == 0
        text = re.sub(r"\x1b\[[0-9;?]*[a-zA-Z]", "", child.before).replace("\r", "")
        runs[wide] = text[text.index("means over seeds") :]
    table = [line for line in runs[False].splitlines() if line[:1] in "┏┃┡│└"]
    assert table and all(len(line) <= columns for line in table)
    assert "…" not in runs[False] and "…" not in runs[True]
    header = table[1]
    for name in ("maze", "method", "deployed", "gap", "p vs best", "seeds"):  # what picks the best, at 80 columns
        assert name in header
    assert columns < 120 or all(name in header for name in ("final return", "95% CI", "optimal"))
    (run_dir,) = list((tmp_path / "out").iterdir())[:1]
    summary = list(csv.DictReader(open(run_dir / "summary.csv")))
    names = [c.strip() for c in header.strip("┃").split("┃")]
    body = [line for line in table if line.startswith("│")]
    for row in summary:  # every number printed whole, to the column's precision
        line = next(line for line in body if f" {row['method']} " in line)
        cells = dict(zip(names, (c.strip() for c in line.strip("│").split("│")), strict=True))
        for name, key in (("deployed", "value"), ("final return", "final_return")):
            if name in cells:
                shown = cells[name].rstrip("*")
                assert abs(float(shown) - float(row[key])) <= 0.5 * 10 ** -len(shown.partition(".")[2]), name
        assert "95% CI" not in cells or (cells["95% CI"].startswith("[") and cells["95% CI"].endswith("]"))
    assert runs[False].count("final return: mean over seeds") == 1  # the legend once
    every = all(name in header for name in ("IQM", "p vs best", "steps/s", "time s"))
    assert ("not shown at this width:" in runs[False]) == (not every)
    assert not every or columns > 80  # at 80 columns some must go
    assert "not shown" not in runs[True] and "time s" in runs[True]
