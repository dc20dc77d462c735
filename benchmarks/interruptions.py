"""The long interruption schedule: run it before calling a change to the runner, the writer or the CLI done.

    python benchmarks/interruptions.py [--trials 200] [--seed 1] [--keep DIR] [--cluster-waits 20] [--readers 50]

Each trial starts `mwurl run` or `mwurl compare` on a five-method config (reward-experts rated by the simulated
person), sends SIGINT, two SIGINTs, SIGTERM or SIGKILL at a seeded moment (start-up, the tasks, the final sort, the
summary, compare's figures) with --jobs 1 or 2, at the default checkpoint period, checks the stop (exit 130/143 or
killed, within 2 s, one line, no traceback, no process of the run left), resumes, and compares every CSV byte for
byte with an uninterrupted run. It prints a line per trial (with the seed and trial that replay it), the counts per
signal and moment, and exits 1 if any promise broke. About 7 s a trial on two cores. With --cluster-waits N it
also sends N first signals (SIGTERM and SIGINT in turn) at seeded moments while `mwurl run` waits for a cluster that
never answers (a local port that takes the connection and says nothing): each must end the command with its exit
code, the one line, and no folder. With --readers N it also sends N signals (SIGINT, two SIGINTs, SIGTERM) at
seeded moments of report, plot, compare, export and status --watch on copies of a finished folder: each must end
with 0 or its code and at most one line, and leave its folder as it was but for whole files of its own.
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

from commands import mwurl_command  # noqa: E402
from interruptions import CONFIG, _env, counts, run_readers, run_schedule  # noqa: E402
from moments import traced  # noqa: E402

NOTHING = "interrupted before the run started; nothing was written"


def cluster_waits(n: int, seed: int, base: Path) -> list[str]:
    """n first signals while the command waits for a cluster; the problems found (one line each)."""
    import random
    import signal
    import socket
    import subprocess

    rng, problems = random.Random(seed), []
    server = socket.create_server(("127.0.0.1", 0))  # takes connections, never answers: Dask waits for its timeout
    silent = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    config = base / "waits.yaml"
    config.write_text(CONFIG)
    for i in range(n):
        signum = (signal.SIGTERM, signal.SIGINT)[i % 2]
        out = base / f"wait-{i}"
        cmd = [*mwurl_command(), "run", str(config), "--out", str(out), "--cluster", silent]
        env = traced(_env())
        proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env)
        for line in proc.stderr:  # the wait has begun
            if line.strip() == "moment: waiting for the cluster":
                break
        delay = rng.uniform(0.0, 2.0)
        time.sleep(delay)  # a seeded moment inside the wait (it lasts several seconds)
        sent = time.perf_counter()
        proc.send_signal(signum)
        err = [line.strip() for line in proc.stderr if not line.startswith("moment: ")]
        code, took = proc.wait(), time.perf_counter() - sent
        ok = code == 128 + signum and err == [NOTHING] and not out.exists()
        print(
            f"[wait {i + 1}/{n}] {signum.name} at {delay:.2f} s into the wait: exit {code} in {took:.2f} s: "
            + ("ok" if ok else f"PROBLEM {err}"),
            flush=True,
        )
        if not ok:
            problems.append(f"wait {i}: exit {code}, {err}, folder left: {out.exists()}")
    server.close()
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--keep", type=Path, help="keep the folders here (default: a temporary folder, removed)")
    parser.add_argument("--exit-within", type=float, default=2.0, help="a stop slower than this is a problem")
    parser.add_argument("--cluster-waits", type=int, default=0, help="signals while waiting for a cluster")
    parser.add_argument("--readers", type=int, default=0, help="signals during report, plot, compare, export, watch")
    args = parser.parse_args()
    base = args.keep or Path(tempfile.mkdtemp(prefix="mwurl-interruptions-"))
    base.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    try:
        outcomes = (
            run_schedule(args.seed, args.trials, base, lambda line: print(line, flush=True), args.exit_within)
            if args.trials
            else []
        )
        waits = cluster_waits(args.cluster_waits, args.seed, base) if args.cluster_waits else []
        readers = (
            run_readers(args.seed, args.readers, base, lambda line: print(line, flush=True)) if args.readers else []
        )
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
    if args.cluster_waits:
        print(f"{args.cluster_waits} signals while waiting for a cluster; {len(waits)} problems")
    if args.readers:
        print(f"{args.readers} signals during the readers and writers beside a run; {len(readers)} problems")
        for line in readers:
            print(f"PROBLEM {line}")
    return 1 if problems or waits or readers else 0


if __name__ == "__main__":
    sys.exit(main())
