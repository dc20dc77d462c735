"""What reading a Gymnasium environment's model costs: importing Gymnasium, making the environment, and mwurl's
conversion of its P (merging, ends, reachability, validation), for FrozenLake 8x8, CliffWalking and Taxi (plain and
rainy); the target is under 0.5 s for Taxi, import included. Prints figures; nothing here is a test.

    pip install '.[gym]' && python benchmarks/gym_load.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

ENVS = ("gym:FrozenLake8x8-v1", "gym:CliffWalking-v1", "gym:Taxi-v4", "gym:Taxi-v4?is_rainy=true")
REPEATS = 5


def cold(entry: str) -> float:
    """A fresh interpreter: import Gymnasium and mwurl's importer, make and convert once; seconds."""
    code = (
        "import time; t = time.perf_counter(); from mwurl_cli.model.gym_import import load_gym, parse_source; "
        f"load_gym(parse_source({entry!r}, 'bench')); print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return float(out.stdout.strip())


def warm(entry: str) -> float:
    """Gymnasium already imported: make and convert (the cache cleared each time); seconds."""
    from mwurl_cli.model.gym_import import load_gym, parse_source

    times = []
    for _ in range(REPEATS):
        load_gym.cache_clear()
        t = time.perf_counter()
        load_gym(parse_source(entry, "bench"))
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    print(f"{'environment':<28} {'states':>6} {'cold s (import+make+read)':>26} {'warm s (make+read)':>19}")
    from mwurl_cli.model.gym_import import load_gym, parse_source

    for entry in ENVS:
        mdp = load_gym(parse_source(entry, "bench"))
        c = statistics.median(cold(entry) for _ in range(3))
        print(f"{entry:<28} {mdp.n_states:>6} {c:>26.3f} {warm(entry):>19.4f}")
    print("target: Taxi under 0.5 s, import included (the cold column)")


if __name__ == "__main__":
    main()
