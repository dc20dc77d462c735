"""Study scale: many tiny tasks through `mwurl run`, and the commands that read the folder afterwards.

    python benchmarks/many_tasks.py [--tasks 1000 10000 100000] [--cluster-tasks 100000] [--python PYTHON]

Each size is Q-learning on FrozenLake 4x4, 20 episodes a task (about 0.2 ms of kernel and 0.3 ms of exact
evaluation), only `--seeds N` changed, run as a user runs it: `mwurl run --jobs 2 --quiet`, stderr to a file. For
each size it prints the wall time, the marginal cost per task against the size before, the main process's max RSS
(its VmHWM, read from /proc while it runs: the workers are not counted), the size of the files that record tasks
(manifest.json and the journal of finished tasks), and the wall time of `check`, `status` and `compare --no-plots`
on the folder, with the RSS of compare. `--cluster-tasks N` runs N tasks on `--cluster local:2` as well and checks
that its rows are byte for byte those of `--jobs 2` (the size must be one of --tasks). `--python` runs another
checkout's mwurl (its interpreter, with that checkout installed), side by side; its folder layout may differ.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIG = """\
name: many
mazes: [{maze}]
dynamics: {{slip: 0.6666666666666666}}
rewards: {{step: 0, goal: 1, hole: 0}}
gamma: 0.99
max_steps: 100
episodes: 20
seeds: {seeds}
eval_every: 10
methods:
  q-learning: {{alpha: 0.1}}
"""
#: The files that record finished tasks (whichever of them a folder has).
RECORDS = ("manifest.json", "tasks.journal")


def mwurl(python: str) -> list[str]:
    exe = Path(python).with_name("mwurl")
    return [str(exe)] if exe.exists() else [python, "-m", "mwurl_cli"]


def high_water(pid: int) -> int:
    """The process's peak resident set so far (VmHWM), in bytes; 0 once it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def timed(args: list[str], log: Path, cwd: Path) -> tuple[float, int, int]:
    """(wall seconds, the main process's peak RSS in bytes, exit code) of one command."""
    with open(log, "wb") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=err, cwd=cwd)
        peak, done = [0], threading.Event()

        def watch() -> None:
            while not done.wait(0.05):
                peak[0] = max(peak[0], high_water(proc.pid))

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        code = proc.wait()
        wall = time.perf_counter() - start
        done.set()
        watcher.join()
    return wall, peak[0], code


def rows_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for name in ("episodes.csv", "evals.csv"):
        h.update((folder / name).read_bytes())
    return h.hexdigest()[:16]


def one_size(python: str, base: Path, tasks: int, where: list[str]) -> dict:
    config = base / f"many-{tasks}.yaml"
    config.write_text(CONFIG.format(maze=ROOT / "mazes" / "frozenlake4.txt", seeds=tasks))
    out = base / f"out-{tasks}-{where[-1].replace(':', '')}"
    cmd = mwurl(python)
    wall, rss, code = timed([*cmd, "run", str(config), "--out", str(out), "--quiet", *where], base / "run.log", base)
    if code != 0:
        sys.exit(f"mwurl run failed ({code}): {(base / 'run.log').read_text()[-2000:]}")
    (folder,) = list(out.iterdir())
    sizes = {name: (folder / name).stat().st_size for name in RECORDS if (folder / name).exists()}
    row = {"tasks": tasks, "where": " ".join(where), "wall": wall, "rss": rss, "records": sizes}
    row["lines"] = sum(1 for _ in open(base / "run.log", "rb"))
    for verb, extra in (("check", []), ("status", []), ("compare", ["--no-plots"])):
        seconds, peak, code = timed([*cmd, verb, str(folder), *extra], base / f"{verb}.log", base)
        row[verb] = (seconds, peak, code)
    row["digest"] = rows_digest(folder)
    return row


def report(rows: list[dict]) -> None:
    print(
        f"{'tasks':>8} {'where':>16} {'wall s':>8} {'ms/task':>8} {'marginal':>9} {'RSS MB':>7} "
        f"{'records MB':>11} {'stderr':>7} {'check s':>8} {'status s':>8} {'compare s':>9} {'MB':>6}"
    )
    before = None
    for r in rows:
        marginal = ""
        if before is not None and r["where"] == before["where"]:
            marginal = f"{(r['wall'] - before['wall']) / (r['tasks'] - before['tasks']) * 1e3:.3f}"
        records = sum(r["records"].values()) / 1e6
        print(
            f"{r['tasks']:8d} {r['where']:>16} {r['wall']:8.1f} {r['wall'] / r['tasks'] * 1e3:8.3f} {marginal:>9} "
            f"{r['rss'] / 1e6:7.0f} {records:11.2f} {r['lines']:7d} {r['check'][0]:8.2f} {r['status'][0]:8.2f} "
            f"{r['compare'][0]:9.2f} {r['compare'][1] / 1e6:6.0f}"
        )
        for verb in ("check", "status", "compare"):
            if r[verb][2] != 0:
                print(f"  note: {verb} exited {r[verb][2]}")
        before = r


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--cluster-tasks", type=int, default=0, help="also on --cluster local:2 (one of --tasks)")
    parser.add_argument("--python", default=sys.executable, help="the interpreter whose mwurl runs")
    parser.add_argument("--keep", type=Path, help="keep the folders here")
    args = parser.parse_args()
    base = args.keep or Path(tempfile.mkdtemp(prefix="mwurl-many-"))
    base.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("COLUMNS", "120")
    rows = []
    try:
        for n in sorted(args.tasks):
            rows.append(one_size(args.python, base, n, ["--jobs", "2"]))
            print(f"[{n} tasks on --jobs 2: {rows[-1]['wall']:.1f} s]", file=sys.stderr, flush=True)
        if args.cluster_tasks:
            rows.append(one_size(args.python, base, args.cluster_tasks, ["--cluster", "local:2"]))
            local = next(r for r in rows if r["tasks"] == args.cluster_tasks and r["where"] == "--jobs 2")
            same = "identical" if rows[-1]["digest"] == local["digest"] else "DIFFERENT"
            ratio = rows[-1]["wall"] / local["wall"]
            print(f"[cluster: rows {same} to --jobs 2; wall {ratio:.2f}x]", file=sys.stderr, flush=True)
        report(rows)
        print(
            f"\nmwurl: {args.python}; rows digest per size: "
            + ", ".join(f"{r['tasks']} {r['where']} {r['digest']}" for r in rows)
        )
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
