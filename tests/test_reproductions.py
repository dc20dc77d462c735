"""The reproductions of configs/reproductions/ through the CLI, each held to the published number within the
tolerance benchmarks/reproductions.py states (3 standard errors of mwurl's mean, or 3 standard deviations of a
seed where the book shows one run, plus the precision a figure is read to)."""

from __future__ import annotations

import importlib.util

import pytest
from conftest import ROOT
from typer.testing import CliRunner

from mwurl_cli.analysis.reproductions import Claim, Order
from mwurl_cli.cli import app

_spec = importlib.util.spec_from_file_location("reproductions", ROOT / "benchmarks" / "reproductions.py")
reproductions = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reproductions)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(reproductions.REPRODUCTIONS))
def test_the_reproduction_holds(name, tmp_path):
    config = ROOT / "configs" / "reproductions" / f"{name}.yaml"
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    (run_dir,) = list(tmp_path.iterdir())
    lines = [line for line in reproductions.REPRODUCTIONS[name](run_dir) if isinstance(line, Claim | Order)]
    assert lines
    for line in lines:
        assert line.holds, reproductions.row(line)


def test_a_claim_fails_outside_its_tolerance():
    """The check can fail: a published number 3 SE + reading away from mwurl's, or an order reversed."""
    import numpy as np

    from mwurl_cli.analysis.reproductions import Measure, claim

    m = Measure(np.array([-50.0, -48.0, -52.0, -49.0, -51.0]))  # mean -50, SE 0.707
    assert claim("x", -50 + 3 * m.se + 2.4, m, "se", 2.5).holds
    assert not claim("x", -50 + 3 * m.se + 2.6, m, "se", 2.5).holds
    assert not Order("x", m, Measure(m.per_seed + 1)).holds
    assert Order("x", Measure(m.per_seed + 5), m).holds and Order("x", m, Measure(m.per_seed + 0.1), "same").holds
