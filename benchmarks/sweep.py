"""A 1,000-task sweep end to end: 10 alphas x 10 epsilons x 10 seeds of Q-learning on FrozenLake 8x8 (slip 2/3,
100 steps), 2,000 episodes each, through `mwurl run --jobs 2` as a user runs it; then `mwurl compare` on its folder.

Prints the wall time, the compute inside the kernels and the exact evaluations (from the manifest's per-task
timings, summed over tasks and divided by the two workers), the share of the wall time outside them (the target:
under 10%), the wall time of the same tasks with one episode each (what the sweep costs with nothing to
compute), and the time of the comparison (the target: under 10 s). With --cluster, the same sweep side by side on
`--cluster local:2` (a Dask LocalCluster of two workers; pip install '.[dask]'): its wall time, its start-up and
its cost per task against --jobs 2. Nothing here is a test.

    python benchmarks/sweep.py [--episodes N] [--seeds N] [--cluster]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CONFIG = """\
name: sweep-bench
mazes: [{root}/mazes/frozenlake8.txt]
dynamics: {{slip: 2/3}}
rewards: {{step: 0, goal: 1, hole: 0}}
gamma: 0.99
episodes: {episodes}
max_steps: 100
seeds: {seeds}
eval_every: {{log: 50}}
methods:
  q-learning: {{alpha: 0.1, epsilon: 0.1}}
sweep:
  params:
    methods.q-learning.alpha: [0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9]
    methods.q-learning.epsilon: [0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7]
"""


def mwurl() -> list[str]:
    exe = Path(sys.executable).with_name("mwurl")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "mwurl_cli"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--cluster", action="store_true", help="also on --cluster local:2, side by side")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "sweep.yaml"
        config.write_text(CONFIG.format(root=ROOT, episodes=args.episodes, seeds=args.seeds))
        t = time.perf_counter()
        subprocess.run([*mwurl(), "run", str(config), "--out", tmp, "--jobs", "2"], check=True, capture_output=True)
        wall = time.perf_counter() - t
        (folder,) = [p for p in Path(tmp).iterdir() if p.is_dir()]
        tasks = json.loads((folder / "manifest.json").read_text())["tasks"]
        kernel = sum(t["seconds"] for t in tasks.values())
        evaluation = sum(t["eval_seconds"] for t in tasks.values())
        inside = (kernel + evaluation) / 2
        rows = sum(t["rows"]["episodes.csv"] for t in tasks.values())
        t = time.perf_counter()
        subprocess.run([*mwurl(), "compare", str(folder)], check=True, capture_output=True)
        compare = time.perf_counter() - t
        empty = Path(tmp) / "empty"
        config.write_text(CONFIG.format(root=ROOT, episodes=1, seeds=args.seeds))
        t = time.perf_counter()
        subprocess.run([*mwurl(), "run", str(config), "--out", empty, "--jobs", "2"], check=True, capture_output=True)
        floor = time.perf_counter() - t
    print(f"tasks {len(tasks)}, episode rows {rows:,}")
    print(f"mwurl run --jobs 2: wall {wall:.1f} s; kernels {kernel:.1f} s and exact evaluations {evaluation:.1f} s of")
    print(f"  compute over 2 workers = {inside:.1f} s of the wall; outside them {wall - inside:.1f} s, ")
    print(f"  {100 * (wall - inside) / wall:.1f}% of the wall time (target under 10%)")
    print(f"the same {len(tasks)} tasks of one episode each: {floor:.1f} s (start-up, handing them out, the summary:")
    print(f"  with nothing to compute, {100 * floor / (floor + inside):.0f}% of the wall would be outside the kernels)")
    print(f"mwurl compare on the folder: {compare:.1f} s (target under 10 s)")
    if args.cluster:
        on_cluster(args, wall, len(tasks))


def on_cluster(args: argparse.Namespace, jobs_wall: float, n_tasks: int) -> None:
    """The same sweep on --cluster local:2, and a one-task run to time the cluster's start-up."""
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "sweep.yaml"
        config.write_text(CONFIG.format(root=ROOT, episodes=args.episodes, seeds=args.seeds))
        t = time.perf_counter()
        subprocess.run(
            [*mwurl(), "run", str(config), "--out", tmp, "--cluster", "local:2"], check=True, capture_output=True
        )
        wall = time.perf_counter() - t
        one = Path(tmp) / "one.yaml"
        one.write_text(CONFIG.format(root=ROOT, episodes=1, seeds=1).split("sweep:")[0])
        starts = []
        for flag in (["--jobs", "2"], ["--cluster", "local:2"]):
            t = time.perf_counter()
            subprocess.run([*mwurl(), "run", str(one), "--out", tmp, *flag], check=True, capture_output=True)
            starts.append(time.perf_counter() - t)
    per_task = (wall - starts[1] - (jobs_wall - starts[0])) / n_tasks
    print(f"--cluster local:2: wall {wall:.1f} s against --jobs 2 {jobs_wall:.1f} s ({wall / jobs_wall:.2f}x)")
    print(f"  a one-task run: {starts[1]:.2f} s on the cluster, {starts[0]:.2f} s with --jobs 2 (start-up and close)")
    print(f"  cost per task beyond --jobs 2's: {1000 * per_task:.1f} ms")


if __name__ == "__main__":
    main()
