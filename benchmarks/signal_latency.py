"""How soon a signal stops a run whose exact evaluation is the longest a config allows.

    python benchmarks/signal_latency.py [--size 1000] [--max-steps 10000] [--trials 3] [--baseline DIR]

An open SIZE x SIZE maze (start in one corner, goal in the other) at max_steps MAX_STEPS: with 10^6 states and
10^4 steps one exact evaluation is 10^10 state-steps, the largest `max_steps x states` a config may ask for, and
minutes of compiled work. Each checkout first runs a tiny config, so that its kernels are in numba's cache; then
`mwurl run` of one Q-learning task of 2 episodes is started (one task: it runs in the command's own process), and
SIGINT is sent at a seeded moment 15-25 s after the kernels' warm-up began (its first exact evaluation, minutes
long, is running then; in its first seconds the warm-up is still in Python). Printed per trial: the seconds from
the signal to the exit, the exit code and the stop's line; then the slowest against the target (2 s). With
--baseline DIR the same trials run on the checkout in DIR (through PYTHONPATH), each given up after --give-up
seconds (a baseline whose evaluation is one compiled call ignores the signal until it returns), and the ratio of
the medians is printed.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from moments import traced  # noqa: E402

TARGET = 2.0


def write_maze(path: Path, size: int) -> None:
    rows = ["." * size] * size
    rows = ["S" + rows[0][1:], *rows[1:-1], rows[-1][:-1] + "G"]
    path.write_text("\n".join(rows) + "\n")


def command(code: Path | None) -> tuple[list[str], dict[str, str]]:
    """The installed mwurl, or another checkout's through PYTHONPATH and -P (so that the working directory, where
    this checkout may be, is not put before it on sys.path)."""
    env = traced()  # the test harness's hook says the moments on stderr (tests/moments.py)
    if code is None:
        exe = Path(sys.executable).with_name("mwurl")
        return ([str(exe)] if exe.exists() else [sys.executable, "-m", "mwurl_cli"]), env
    return [sys.executable, "-P", "-m", "mwurl_cli"], {**env, "PYTHONPATH": f"{code}{os.pathsep}{env['PYTHONPATH']}"}


def trial(config: Path, out: Path, delay: float, code: Path | None, give_up: float) -> tuple[float, int, str]:
    """(seconds from the signal to the exit, exit code, the stop's line); the exit code is None when given up."""
    argv, env = command(code)
    proc = subprocess.Popen(
        [*argv, "run", str(config), "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        for line in proc.stderr:
            if line.strip() == "moment: kernels":
                break
        time.sleep(delay)  # the seeded moment, inside the warm-up's exact evaluation
        sent = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=give_up)
        except subprocess.TimeoutExpired:
            return give_up, None, f"still running {give_up:.0f} s after the signal (given up)"
        said = [x for x in err.splitlines() if x.strip() and not x.startswith("moment: ")]
        return time.perf_counter() - sent, proc.returncode, said[-1] if said else ""
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def warm(base: Path, code: Path | None) -> None:
    """One run of a tiny config: the checkout's kernels compiled into numba's cache before any trial."""
    (base / "tiny.txt").write_text("S.G\n")
    tiny = base / "tiny.yaml"
    tiny.write_text(f"name: tiny\nmazes: [{base / 'tiny.txt'}]\nepisodes: 2\nmethods:\n  q-learning: {{}}\n")
    argv, env = command(code)
    subprocess.run([*argv, "run", str(tiny), "--out", str(base / "warm")], check=True, capture_output=True, env=env)


def run_trials(label: str, config: Path, base: Path, args: argparse.Namespace, code: Path | None) -> list[float]:
    warm(base, code)
    rng, took = random.Random(args.seed), []
    for i in range(args.trials):
        delay = rng.uniform(15.0, 25.0)
        seconds, exit_code, line = trial(config, base / f"{label}-{i}", delay, code, args.give_up)
        took.append(seconds)
        print(
            f"{label} trial {i + 1}: SIGINT {delay:.2f} s into the warm-up, exit {exit_code} {seconds:.2f} s later: "
            f"{line[:100]}",
            flush=True,
        )
    return took


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=1000)
    parser.add_argument("--max-steps", type=int, default=10_000)
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--baseline", type=Path, help="another checkout, measured the same way")
    parser.add_argument("--give-up", type=float, default=120.0, help="seconds after the signal a trial is given up")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="mwurl-latency-") as tmp:
        base = Path(tmp)
        write_maze(base / "open.txt", args.size)
        config = base / "big.yaml"
        config.write_text(
            f"name: big\nmazes: [{base / 'open.txt'}]\nepisodes: 2\nmax_steps: {args.max_steps}\nseeds: 1\n"
            "methods:\n  q-learning: {}\n"
        )
        print(
            f"{args.size}x{args.size} open maze, max_steps {args.max_steps}: "
            f"{args.size**2 * args.max_steps:.3g} state-steps an exact evaluation",
            flush=True,
        )
        took = run_trials("mwurl", config, base, args, None)
        slowest = max(took)
        print(
            f"slowest stop {slowest:.2f} s after the signal (target {TARGET} s): "
            f"{'met' if slowest <= TARGET else 'missed'}"
        )
        if args.baseline:
            before = run_trials("baseline", config, base, args, args.baseline)
            ratio = statistics.median(before) / statistics.median(took)
            print(
                f"baseline median {statistics.median(before):.2f} s (given up at {args.give_up:.0f} s), mwurl "
                f"{statistics.median(took):.2f} s: {ratio:.0f}x sooner"
            )
    return 0 if slowest <= TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
