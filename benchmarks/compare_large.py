"""`mwurl compare` on a folder of 10 million episode rows: its wall time and peak memory (targets: under 5 s and
2 GiB), with polars installed (the parquet extra) and, side by side, without it. The folder is made first by
`mwurl run` (Q-learning on the tiny maze, 2 seeds of 5 million episodes: about 25 s). Nothing here is a test.

    pip install '.[parquet]' && python benchmarks/compare_large.py [--episodes N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIG = """\
name: large
mazes: [{root}/mazes/tiny.txt]
rewards: {{step: -1, goal: 0, hole: -10}}
episodes: {episodes}
max_steps: 30
seeds: 2
eval_every: {{log: 50}}
methods:
  q-learning: {{alpha: 0.5}}
"""
#: mwurl in a child that prints its own peak resident memory (KiB) last on stderr; optionally without polars.
CHILD = (
    "import atexit, resource, sys\n"
    "atexit.register(lambda: print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr))\n"
    "{hide}from mwurl_cli.__main__ import main\nsys.argv[0] = 'mwurl'\nmain()\n"
)


def timed(args: list[str], polars: bool = True) -> tuple[float, float]:
    """(wall seconds, peak resident GiB) of `mwurl ARGS` in a child process of its own."""
    code = CHILD.format(hide="" if polars else "sys.modules['polars'] = None\n")
    t = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True, text=True)
    return time.perf_counter() - t, int(done.stderr.strip().splitlines()[-1]) / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5_000_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "large.yaml"
        config.write_text(CONFIG.format(root=ROOT, episodes=args.episodes))
        made, _ = timed(["run", str(config), "--out", tmp, "--jobs", "2"])
        (folder,) = [p for p in Path(tmp).iterdir() if p.is_dir()]
        rows = sum(1 for _ in open(folder / "episodes.csv")) - 1
        size = os.path.getsize(folder / "episodes.csv") / 2**20
        print(f"made {rows:,} episode rows ({size:.0f} MiB) in {made:.1f} s")
        wall, peak = timed(["compare", str(folder)])
        print(f"mwurl compare, polars reading: {wall:.1f} s, peak {peak:.2f} GiB (targets 5 s, 2 GiB)")
        wall2, peak2 = timed(["compare", str(folder)], polars=False)
        print(f"mwurl compare, csv module reading: {wall2:.1f} s, peak {peak2:.2f} GiB ({wall2 / wall:.1f}x)")


if __name__ == "__main__":
    main()
