"""Kernels whose numba is imported at their first call: the main process of a pooled run, compare, check and
export never import it; kernels calling kernels of other modules compile; first calls from threads at once."""

from __future__ import annotations

import subprocess
import sys

from conftest import THREE_METHODS, write

from mwurl_cli.config import load_config
from mwurl_cli.run.runner import run_experiment


def _python(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


def _commands_import_numba(*argvs: list[str]) -> str:
    code = "import sys\nfrom mwurl_cli.cli import app\n"
    for argv in argvs:
        code += f"try:\n    app({argv!r})\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
    return code + "print('numba imported:', 'numba' in sys.modules)"


def test_a_pooled_run_compare_check_and_export_never_import_numba_in_this_process(tmp_path):
    config = write(tmp_path / "short.yaml", THREE_METHODS.format(name="short"))
    run_dir = run_experiment(load_config(config), tmp_path / "made", jobs=1).run_dir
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


def test_a_run_in_this_process_compiles_kernels_that_call_kernels_of_other_modules():
    """q-learning's kernel inlines kernels.py's step and first_state and its own module's epsilon_at; sarsa's
    imports epsilon_at from q_learning: after the first call every stand-in is a numba dispatcher everywhere."""
    out = _python(
        "import sys\nfrom mwurl_cli.model import jit\nfrom mwurl_cli.methods import q_learning, sarsa\n"
        "from mwurl_cli.model import kernels\nprint('before:', 'numba' in sys.modules)\n"
        "print(q_learning.epsilon_at(5, q_learning.QHyper(0.1, 0.9, 0.5, 0.1, 10, 20)))\n"
        "from numba.core.registry import CPUDispatcher\n"
        "print('after:', all(isinstance(f, CPUDispatcher) for f in (q_learning.run_q_learning, sarsa.epsilon_at,"
        " kernels.step, q_learning.step)))\n"
        "@jit.njit(cache=False)\ndef later(x):\n    return x + 1\n"
        "print('later:', isinstance(later, CPUDispatcher), later(1))\n"
    )
    assert "before: False" in out and "0.3" in out, out
    assert "after: True" in out and "later: True 2" in out, out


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
