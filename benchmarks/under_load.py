"""The test suite on a busy machine: N busy loops run beside pytest (as on a contributor's laptop or a shared CI
runner), the suite runs R times in a row, and each run's wall time and failures are printed.

    python benchmarks/under_load.py [--loops 2] [--repeats 3] [-- PYTEST ARGS...]

The loops are processes spinning on the CPU at normal priority, started before the first run and killed after the
last (and if this script is stopped). Nothing here is a test: it prints what the suite did under that load.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPIN = "while True:\n    pass\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loops", type=int, default=2, help="busy loops beside the suite")
    parser.add_argument("--repeats", type=int, default=3, help="runs of the suite, one after the other")
    parser.add_argument("pytest", nargs="*", help="arguments for pytest (after --), e.g. -m 'not slow'")
    args = parser.parse_args()
    loops = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(args.loops)]
    failed = 0
    try:
        for k in range(args.repeats):
            started = time.perf_counter()
            done = subprocess.run(
                [sys.executable, "-m", "pytest", "-q", *args.pytest], cwd=ROOT, capture_output=True, text=True
            )
            wall = time.perf_counter() - started
            tail = [line for line in done.stdout.splitlines() if line.strip()][-1:]
            failures = [line for line in done.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
            failed += done.returncode != 0
            load = os.getloadavg()[0]
            print(
                f"run {k + 1}/{args.repeats} beside {args.loops} busy loops: {wall:.0f} s, exit {done.returncode}, "
                f"load {load:.1f}: {tail[0] if tail else ''}",
                flush=True,
            )
            for line in failures:
                print(f"  {line}", flush=True)
    finally:
        for loop in loops:
            loop.send_signal(signal.SIGKILL)
            loop.wait()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
