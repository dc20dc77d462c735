"""The long interruption schedule: run it before calling a change to the runner, the writer or the CLI done.

    python benchmarks/interruptions.py [--trials 200] [--seed 1] [--keep DIR]

Each trial starts `mwurl run` or `mwurl compare` on a five-method config (reward-experts rated by the simulated
person), sends SIGINT, two SIGINTs, SIGTERM or SIGKILL at a seeded moment (start-up, the tasks, the final sort, the
summary, compare's figures) with --jobs 1 or 2, at the default checkpoint period, checks the stop (exit 130/143 or
killed, within 2 s, one line, no traceback, no process of the run left), resumes, and compares every CSV byte for
byte with an uninterrupted run. It prints a line per trial (with the seed and trial that replay it), the counts per
signal and moment, and exits 1 if any promise broke. About 7 s a trial on two cores.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from interruptions import counts, run_schedule  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--keep", type=Path, help="keep the folders here (default: a temporary folder, removed)")
    parser.add_argument("--exit-within", type=float, default=2.0, help="a stop slower than this is a problem")
    args = parser.parse_args()
    base = args.keep or Path(tempfile.mkdtemp(prefix="mwurl-interruptions-"))
    base.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    try:
        outcomes = run_schedule(args.seed, args.trials, base, lambda line: print(line, flush=True), args.exit_within)
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)
    table = counts(outcomes)
    moments = sorted({m for _, m in table})
    signals = sorted({s for s, _ in table})
    print(f"\n{'moment':55} " + " ".join(f"{s:>12}" for s in signals) + f" {'all':>6}")
    for m in moments:
        print(
            f"{m:55} "
            + " ".join(f"{table.get((s, m), 0):12d}" for s in signals)
            + f" {sum(table.get((s, m), 0) for s in signals):6d}"
        )
    by_jobs = Counter(o.trial.jobs for o in outcomes)
    by_command = Counter(o.trial.command for o in outcomes)
    problems = [o for o in outcomes if o.problem]
    stopped = [o for o in outcomes if o.code != 0]
    slowest = max((o.seconds_to_exit for o in stopped), default=0.0)
    print(
        f"\n{len(outcomes)} trials ({dict(by_jobs)} by --jobs, {dict(by_command)} by command) in "
        f"{time.perf_counter() - started:.0f} s; {len(stopped)} stopped by their signal, slowest exit "
        f"{slowest:.2f} s after it; {len(problems)} problems"
    )
    for o in problems:
        print(f"PROBLEM {o.trial} ({o.moment}): {o.problem}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
