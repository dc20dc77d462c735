"""Config loading: defaults, fractions, overrides, and every kind of bad value with its place."""

from __future__ import annotations

import pytest
import yaml
from conftest import ROOT, write

from mwurl_cli.config.load import config_to_dict, load_config, parse_config, parse_override, select_methods
from mwurl_cli.errors import MwurlError

BASE = f"""\
name: t
mazes: [{ROOT / "mazes" / "open5.txt"}]
episodes: 20
methods:
  q-learning:
    alpha: 0.5
"""


def test_quickstart_loads():
    cfg = load_config(ROOT / "configs" / "quickstart.yaml")
    assert (
        cfg.name == "quickstart" and cfg.method_names[0] == "q-learning" and "policy-experts@q-star" in cfg.method_names
    )
    assert cfg.seeds == (0, 1, 2, 3, 4) and cfg.params_of("q-learning").alpha == 0.5


def test_defaults_and_fractions():
    cfg = parse_config(BASE + "dynamics: {slip: 2/3}\nseeds: [3, 7]\n")
    assert cfg.dynamics.slip == pytest.approx(2 / 3) and cfg.seeds == (3, 7)
    assert cfg.gamma == 1.0 and cfg.max_steps == 200 and cfg.params_of("q-learning").epsilon == 0.1


def test_overrides_are_yaml_scalars_and_win():
    cfg = parse_config(
        BASE,
        overrides=[
            "methods.q-learning.epsilon=0.05",
            "gamma=0.9",
            "dynamics.wind=[0, 1, 1, 0, 0]",
            "dynamics.slip=1/3",
        ],
    )
    assert cfg.params_of("q-learning").epsilon == 0.05 and cfg.gamma == 0.9
    assert cfg.dynamics.wind == (0, 1, 1, 0, 0) and cfg.dynamics.slip == pytest.approx(1 / 3)
    assert parse_override("a.b=true") == (("a", "b"), True)
    assert parse_override("a.b=yes") == (("a", "b"), "yes")  # YAML 1.2: only true and false are booleans
    assert parse_override("a=__import__('os')") == (("a",), "__import__('os')")  # text, never evaluated


def test_round_trip_through_the_saved_config(tmp_path):
    cfg = parse_config(BASE + "dynamics: {slip: 0.2, wind: [0, 0, 1, 1, 0]}\nseeds: 2\n")
    again = load_config(write(tmp_path / "c.yaml", yaml.safe_dump(config_to_dict(cfg))))
    assert config_to_dict(again) == config_to_dict(cfg)


def test_method_variants():
    cfg = parse_config(BASE + "  q-learning@greedy: {epsilon: 0.0}\n")
    assert cfg.method_names == ("q-learning", "q-learning@greedy") and cfg.params_of("q-learning@greedy").epsilon == 0.0
    assert select_methods(cfg, ["q-learning"]).method_names == ("q-learning", "q-learning@greedy")
    assert select_methods(cfg, ["q-learning@greedy"]).method_names == ("q-learning@greedy",)
    with pytest.raises(MwurlError, match="needs a label of at most 40 letters"):
        parse_config(BASE + "  q-learning@: {}\n", "c.yaml")
    with pytest.raises(MwurlError, match="unknown method 'methods.q-lerning'"):
        parse_config(BASE + "  q-lerning@x: {}\n", "c.yaml")


def test_select_methods():
    cfg = select_methods(parse_config(BASE), ["q-learning"])
    assert cfg.method_names == ("q-learning",)
    with pytest.raises(MwurlError, match="did you mean 'q-learning'"):
        select_methods(cfg, ["q-learnin"])


@pytest.mark.parametrize(
    "extra, where, words",
    [
        ("gamma: 1.5\n", "c.yaml:7:8", "gamma must be a number in [0, 1]"),
        ("episodes: 0\n", "c.yaml:7:1", "duplicate key 'episodes' (first at"),
        ("max_steps: true\n", "c.yaml:7:12", "max_steps must be an integer"),
        ("dynamics: {slip: 1}\n", "c.yaml:7:18", "dynamics.slip must be a number in [0, 1)"),
        ("dynamics: {slip: 3/0}\n", "c.yaml:7:18", "dynamics.slip must be"),
        ("dynamics: {cliff: fall}\n", "c.yaml:7:19", "teleport | terminate"),
        ("dynamics: [1]\n", "c.yaml:7:11", "dynamics must be a mapping"),
        ("rewards: {stepp: 1}\n", "c.yaml:7:11", "unknown key 'rewards.stepp'; did you mean 'step'?"),
        ("gama: 0.9\n", "c.yaml:7:1", "unknown key 'gama'; did you mean 'gamma'?"),
        ("seeds: 0\n", "c.yaml:7:8", "seeds must be a count from 1 to 100000"),
        ("seeds: [1, 1]\n", "c.yaml:7:8", "twice"),
        ("eval_every: -3\n", "c.yaml:7:13", "eval_every must be"),
    ],
)
def test_bad_values_name_the_place(tmp_path, extra, where, words):
    with pytest.raises(MwurlError) as e:
        load_config(write(tmp_path / "c.yaml", BASE + extra))
    message = str(e.value)
    assert message.startswith(str(tmp_path / where)), message
    assert words in message


@pytest.mark.parametrize(
    "text, words",
    [
        (BASE.replace("episodes: 20", "episodes: 0"), "episodes must be an integer in [1, 1e+08]; got 0"),
        (BASE.replace("episodes: 20", "episodes: 2.5"), "episodes must be an integer in [1, 1e+08]; got 2.5"),
        (BASE.replace("alpha: 0.5", "alpha: 0"), "methods.q-learning.alpha must be a number in (0, 1]"),
        (BASE.replace("alpha: 0.5", "epsilonn: 0.1"), "did you mean 'epsilon'?"),
        (BASE.replace("alpha: 0.5", "epsilon: 1.2"), "methods.q-learning.epsilon must be a number in [0, 1]"),
        (BASE.replace("q-learning:", "q-lerning:"), "unknown method 'methods.q-lerning'; did you mean 'q-learning'?"),
        (BASE.replace("mazes: [", "mazes: [nowhere.txt, "), "maze file 'nowhere.txt' not found"),
        (
            BASE.replace("mazes: [", "mazes: 3 #"),
            "mazes must be a maze file, a folder or glob of them, a gym:ID environment, a maze family",
        ),
        (BASE.split("methods:")[0] + "methods: {}\n", "methods must map at least one method"),
        ("name: [unclosed\n", "YAML syntax error"),
        ("", "the config is empty"),
        ("- a\n- b\n", "must be a mapping"),
    ],
)
def test_bad_configs(text, words):
    with pytest.raises(MwurlError, match=None) as e:
        parse_config(text, "c.yaml")
    assert words in str(e.value) and str(e.value).startswith("c.yaml")


def test_yaml_syntax_error_has_line_and_column():
    with pytest.raises(MwurlError, match=r"^c.yaml:3:\d+: YAML syntax error"):
        parse_config("name: a\nmazes: [x]\nmethods: {a: [}\n", "c.yaml")


@pytest.mark.parametrize(
    "expr, words",
    [
        ("gamma", "expected KEY=VALUE"),
        ("=3", "expected KEY=VALUE"),
        ("a..b=3", "expected KEY=VALUE"),
        ("gamma=[1,", "not a YAML scalar"),
        ("gamma=2", "--set gamma=2: gamma must be a number in [0, 1]"),
        ("episodes.x=2", "--set episodes.x=2: episodes is not a mapping"),
        (
            "methods.q-learning.alpah=0.2",
            "--set methods.q-learning.alpah=0.2: unknown key 'methods.q-learning.alpah'; did you mean 'alpha'?",
        ),
    ],
)
def test_bad_overrides_name_the_override(expr, words):
    with pytest.raises(MwurlError) as e:
        parse_config(BASE, "c.yaml", overrides=[expr])
    assert words in str(e.value)


def test_missing_and_directory_config(tmp_path):
    with pytest.raises(MwurlError, match="no such config file"):
        load_config(tmp_path / "none.yaml")
    with pytest.raises(MwurlError, match="is a directory"):
        load_config(tmp_path)


def test_replay_file_is_kept_absolute_for_a_later_resume(tmp_path, monkeypatch):
    write(tmp_path / "ratings.txt", "0.5\n")
    monkeypatch.chdir(tmp_path)
    cfg = parse_config(BASE + "  reward-experts: {feedback: replay, replay_file: ratings.txt}\n")
    assert cfg.params_of("reward-experts").replay_file == str(tmp_path / "ratings.txt")
