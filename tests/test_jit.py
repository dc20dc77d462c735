"""Laziness by structure: compiled code lives in kernel modules imported where a kernel runs, so the main process
of a pooled run, compare, check and export never import numba; kernels call kernels of other modules as plain numba
code does (nothing copied or rewritten); first calls from threads at once; the cache goes to the user's folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import THREE_METHODS, write

from mwurl_cli.config.load import load_config
from mwurl_cli.run.runner import RunOptions, run_experiment


def _python(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


def _commands_import_numba(*argvs: list[str]) -> str:
    code = "import sys\nfrom mwurl_cli.cli import app\n"
    for argv in argvs:
        code += f"try:\n    app({argv!r})\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
    return code + "print('numba imported:', 'numba' in sys.modules)"


@pytest.mark.slow
def test_a_pooled_run_compare_check_and_export_never_import_numba_in_this_process(tmp_path):
    config = write(tmp_path / "short.yaml", THREE_METHODS.format(name="short"))
    run_dir = run_experiment(load_config(config), tmp_path / "made", RunOptions(jobs=1)).run_dir
    argvs = [
        ["run", str(config), "--out", str(tmp_path / "pooled"), "--jobs", "2"],
        ["compare", str(run_dir), "--out", str(tmp_path / "cmp")],
        ["check", str(run_dir)],
        ["export", str(run_dir), "--format", "parquet", "--out", str(tmp_path / "pq")],
    ]
    body = "".join(f"    {line}\n" for line in _commands_import_numba(*argvs).splitlines())
    script = write(tmp_path / "main.py", "if __name__ == '__main__':  # spawned workers import it afresh\n" + body)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "numba imported: False" in out.stdout


@pytest.mark.slow
def test_a_method_module_needs_no_numba_and_its_kernels_are_plain_numba_dispatchers():
    """Importing every method (the registry) imports no numba; running Q-learning imports its kernel module, whose
    kernels are numba's own dispatchers, calling the building blocks of model.kernels and, from Sarsa's module, the
    same epsilon_at dispatcher as Q-learning's module holds."""
    out = _python(
        "import sys\nimport numpy as np\nfrom mwurl_cli import methods\nfrom mwurl_cli.methods import Setting\n"
        "from mwurl_cli.methods.q_learning import QLearning, QLearningParams\n"
        "from mwurl_cli.model.maze import parse_maze\nfrom mwurl_cli.model.mdp import build_mdp\n"
        "print('before:', 'numba' in sys.modules, 'mwurl_cli.methods.kernels.q_learning' in sys.modules)\n"
        "agent = QLearning(build_mdp(parse_maze('S.G')), QLearningParams(), Setting(1.0, 10, 5),"
        " np.random.SeedSequence(0))\nprint(agent.run_episodes(0, 5)['steps'].sum() > 0)\n"
        "from numba.core.registry import CPUDispatcher\n"
        "from mwurl_cli.methods.kernels import q_learning, sarsa\nfrom mwurl_cli.model import kernels\n"
        "ks = (q_learning.run_q_learning, q_learning.epsilon_at, sarsa.run_sarsa, kernels.step)\n"
        "print('after:', all(isinstance(k, CPUDispatcher) for k in ks), sarsa.epsilon_at is q_learning.epsilon_at)\n"
    )
    assert "before: False False" in out and "True" in out and "after: True True" in out, out


def test_no_function_or_module_globals_are_copied_anywhere():
    """The lazy wrapper that copied each kernel's globals and swapped dispatchers into the copies is gone: no module
    of the package builds a function object or touches a function's globals."""
    package = Path(__file__).resolve().parent.parent / "mwurl_cli"
    found = [
        f"{p.relative_to(package)}: {word}"
        for p in package.rglob("*.py")
        for word in ("FunctionType(", "__globals__", "__code__")
        if word in p.read_text(encoding="utf-8")
    ]
    assert not found, found


@pytest.mark.slow
def test_the_kernel_cache_goes_to_the_user_cache_folder_never_beside_the_package(tmp_path):
    """With NUMBA_CACHE_DIR unset, numba's cache is in $XDG_CACHE_HOME/mwurl/numba; with it set, there; nothing is
    ever written under the package (an installed one may be read-only, and pip would leave the files behind)."""
    import os

    import mwurl_cli

    package = Path(mwurl_cli.__file__).parent
    before = {p for p in package.rglob("*") if p.suffix in (".nbi", ".nbc")}
    code = "from mwurl_cli.model.mdp import greedy_policy\nimport numpy as np\nprint(greedy_policy(np.eye(3)).sum())"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    for where, extra in ((tmp_path / "xdg", {"XDG_CACHE_HOME": str(tmp_path / "xdg")}), (tmp_path / "own", {})):
        if not extra:
            extra = {"NUMBA_CACHE_DIR": str(where)}
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**env, **extra})
        assert done.returncode == 0 and done.stdout.strip() == "3.0", done.stderr
        found = [p for p in where.rglob("*") if p.suffix in (".nbi", ".nbc")]
        assert found and all("exact" in p.name for p in found), found
    assert {p for p in package.rglob("*") if p.suffix in (".nbi", ".nbc")} == before


@pytest.mark.slow
def test_first_calls_from_threads_at_once_all_get_their_numbers():
    out = _python(
        "import threading\nimport numpy as np\nfrom mwurl_cli.model import mdp\n"
        "q = np.array([[1.0, 2.0], [3.0, 3.0]])\nresults, errors = [], []\n"
        "def go():\n    try:\n        results.append(mdp.greedy_policy(q).tolist())\n"
        "    except Exception as e:\n        errors.append(repr(e))\n"
        "threads = [threading.Thread(target=go) for _ in range(4)]\n"
        "[t.start() for t in threads]; [t.join() for t in threads]\nprint(errors, results)\n"
    )
    assert out.strip() == "[] " + str([[[0.0, 1.0], [0.5, 0.5]]] * 4), out
