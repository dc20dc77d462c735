"""Kernels whose numba is imported at their first call: the main process of a pooled run, compare, check and
export never import it; kernels calling kernels of other modules compile; first calls from threads at once."""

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
def test_kernels_compile_against_each_other_and_forward_from_wherever_they_are_held():
    """q-learning's kernel inlines kernels.py's step and first_state and its own module's epsilon_at; sarsa's imports
    epsilon_at from q_learning. After the first call every kernel has its dispatcher; modules still hold the
    registry's Kernel objects (nothing rewrites them), and a kernel kept in a container before the first call, or
    defined after it, is called all the same."""
    out = _python(
        "import sys\nfrom mwurl_cli.model import jit\nfrom mwurl_cli.methods import q_learning, sarsa\n"
        "from mwurl_cli.model import kernels\nheld = {'f': q_learning.epsilon_at}\n"
        "print('before:', 'numba' in sys.modules)\n"
        "print(held['f'](5, q_learning.QHyper(0.1, 0.9, 0.5, 0.1, 10, 20)))\n"
        "from numba.core.registry import CPUDispatcher\n"
        "ks = (q_learning.run_q_learning, sarsa.epsilon_at, kernels.step, q_learning.step)\n"
        "print('after:', all(type(k) is jit.Kernel and isinstance(k.dispatcher, CPUDispatcher) for k in ks))\n"
        "print('same:', sarsa.epsilon_at is q_learning.epsilon_at)\n"
        "@jit.njit(cache=False)\ndef later(x):\n    return x + 1\n"
        "print('later:', type(later) is jit.Kernel, later(1))\n"
    )
    assert "before: False" in out and "0.3" in out, out
    assert "after: True" in out and "same: True" in out and "later: True 2" in out, out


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
        assert found and all("mdp" in p.name for p in found), found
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
