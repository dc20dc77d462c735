"""The reproductions of configs/reproductions/ through the CLI: `mwurl compare CONFIG` prints each claim of the
config beside mwurl's number with its rule, and every one holds (the same lines benchmarks/reproductions.py
prints). The rules themselves are checked on small cases: a claim fails just outside its tolerance."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from conftest import ROOT, write
from typer.testing import CliRunner

from mwurl_cli.analysis.reproductions import Measure, held_to, ordered
from mwurl_cli.cli import app
from mwurl_cli.errors import MwurlError

_spec = importlib.util.spec_from_file_location("reproductions", ROOT / "benchmarks" / "reproductions.py")
reproductions = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reproductions)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(reproductions.EXTRAS))
def test_compare_prints_every_claim_and_each_holds(name, tmp_path):
    config = ROOT / "configs" / "reproductions" / f"{name}.yaml"
    result = CliRunner().invoke(app, ["compare", str(config), "--out", str(tmp_path), "--no-plots", "--quiet"])
    assert result.exit_code == 0, result.output
    (run_dir,) = list(tmp_path.iterdir())
    measured = reproductions.claims_of(name, run_dir)
    assert measured and f"{len(measured)} of {len(measured)} claims hold by their rules" in result.output
    for m in measured:
        assert m.holds, reproductions.row(m)
        assert m.claim["what"] in result.output and "FAILS" not in result.output


def test_a_claim_fails_just_outside_its_tolerance():
    m = Measure(np.array([-50.0, -48.0, -52.0, -49.0, -51.0]))  # mean -50, SE 0.707
    near = {"published": -50 + 3 * m.se + 2.4, "tolerance": {"se": 3, "read": 2.5}}
    assert held_to(near, m).holds and not held_to({**near, "published": -50 + 3 * m.se + 2.6}, m).holds
    assert held_to({"published": -49.6, "tolerance": {"exact": 0.5}}, -50.0).holds
    assert not held_to({"published": -49.4, "tolerance": {"exact": 0.5}}, -50.0).holds
    assert not ordered({"than": {}}, m, Measure(m.per_seed + 1)).holds
    assert ordered({"than": {}}, Measure(m.per_seed + 5), m).holds
    assert ordered({"than": {}, "holds": "same"}, m, Measure(m.per_seed + 0.1)).holds
    assert not ordered({"than": {}, "holds": "same"}, m, Measure(m.per_seed + 3.5)).holds


BASE = f"""\
name: c
mazes: [{ROOT}/mazes/open5.txt]
episodes: 20
seeds: 2
methods:
  q-learning: {{}}
claims:
"""


@pytest.mark.parametrize(
    "claim, words",
    [
        ("- {what: x, source: y, method: sarsa, measure: value, published: 1}", "method 'sarsa' is not one of"),
        ("- {what: x, source: y, method: q-learning, measure: speed, published: 1}", "measure 'speed' is not"),
        ("- {what: x, source: y, method: q-learning, measure: online_return, published: 1}", "episodes: [first"),
        ("- {what: x, method: q-learning, measure: value, published: 1}", "source must be text"),
        ("- {what: x, source: y, method: q-learning, measure: value}", "published must be"),
        ("- {what: x, source: y, method: q-learning, measure: value, published: 1, tolerance: {se: 3, sd: 1}}", "tol"),
        ("- {what: x, source: y, method: q-learning, measure: value, published: 1, at: {alpha: 1}}", "not a swept"),
    ],
)
def test_a_bad_claim_is_one_line_naming_it(tmp_path, claim, words):
    from mwurl_cli.config.load import load_config

    with pytest.raises(MwurlError, match="claims\\[0\\]") as e:
        load_config(write(tmp_path / "c.yaml", BASE + "  " + claim + "\n"))
    assert words in str(e.value)


def test_a_claim_on_a_method_left_out_is_noted_not_failed(tmp_path):
    config = write(
        tmp_path / "c.yaml",
        BASE.replace("  q-learning: {}", "  q-learning: {}\n  sarsa: {}")
        + "  - {what: sarsa's value, source: nowhere, method: sarsa, measure: value, published: -10, "
        "tolerance: {exact: 100}}\n",
    )
    result = CliRunner().invoke(app, ["run", str(config), "--method", "q-learning", "--out", str(tmp_path / "o")])
    assert result.exit_code == 0, result.output
    assert "sarsa/open5 is not in the folder" in result.output and "0 of 1 claims hold" in result.output


def test_a_folder_run_without_a_claimed_method_still_checks_and_compares(tmp_path):
    """The folder's config keeps a claim on a method that --method left out: check and compare read it, and the
    claim is noted as not in the folder, as the run's own summary noted it."""
    config = write(
        tmp_path / "c.yaml",
        BASE.replace("  q-learning: {}", "  q-learning: {}\n  sarsa: {}")
        + "  - {what: sarsa's value, source: nowhere, method: sarsa, measure: value, published: -10, "
        "tolerance: {exact: 100}}\n",
    )
    assert (
        CliRunner().invoke(app, ["run", str(config), "--method", "q-learning", "--out", str(tmp_path / "o")]).exit_code
        == 0
    )
    (folder,) = list((tmp_path / "o").iterdir())
    assert CliRunner().invoke(app, ["check", str(folder)]).exit_code == 0
    compared = CliRunner().invoke(app, ["compare", str(folder), "--no-plots"])
    assert compared.exit_code == 0 and "sarsa/open5 is not in the folder" in compared.output, compared.output
