"""What a user waits for: `mwurl run` end to end, side by side with mwurl's kernel alone and a plain C loop.

    python benchmarks/end_to_end.py [--baseline DIR] [--repeats N]

Two cases. lake: Q-learning on FrozenLake 8x8 (slip 2/3, 100 steps, gamma 0.99, 1 seed, 200,000 episodes, an
evaluation at the start and the end). holes: Q-learning on a 7x13 maze with holes (slip 0.1, 300 steps, 100,000
episodes, an evaluation every 10). For each: the wall time of `mwurl run --jobs 1` (cached kernels, best of
--repeats), its steps per second, the kernel's own steps per second on the same episodes in this process, and
benchmarks/qlearning.c compiled with cc -O2 (when a C compiler is present) on the same model. --baseline DIR
runs the same commands with another checkout's package (a git worktree of an earlier commit) and prints the ratio.
Nothing here is a test: it prints figures.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mwurl_cli.methods import Setting  # noqa: E402
from mwurl_cli.methods.q_learning import QLearning, QLearningParams  # noqa: E402
from mwurl_cli.model.maze import load_maze, parse_maze  # noqa: E402
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp  # noqa: E402

HOLES = """\
S....H.......
.###.H.###.H.
.H.....#.....
.#.##H.#.###.
.#.....H...#.
...#H#...H...
.H.........HG
"""

CASES = {
    "lake": dict(
        maze="frozenlake8.txt",
        slip="2/3",
        rewards="{step: 0, goal: 1, hole: 0}",
        gamma=0.99,
        episodes=200_000,
        max_steps=100,
        eval_every=200_000,
    ),
    "holes": dict(
        maze="holes.txt",
        slip=0.1,
        rewards="{step: -1, goal: 0, hole: -100}",
        gamma=0.99,
        episodes=100_000,
        max_steps=300,
        eval_every=10,
    ),
}
ALPHA, EPSILON = 0.1, 0.1


def config_text(case: dict, folder: Path) -> str:
    maze = ROOT / "mazes" / case["maze"] if case["maze"] != "holes.txt" else folder / "holes.txt"
    return (
        f"name: e2e\nmazes: [{maze}]\ndynamics: {{slip: {case['slip']}}}\nrewards: {case['rewards']}\n"
        f"gamma: {case['gamma']}\nepisodes: {case['episodes']}\nmax_steps: {case['max_steps']}\nseeds: 1\n"
        f"eval_every: {case['eval_every']}\nmethods:\n  q-learning: {{alpha: {ALPHA}, epsilon: {EPSILON}}}\n"
    )


def model(case: dict, folder: Path):
    maze = load_maze(ROOT / "mazes" / case["maze"]) if case["maze"] != "holes.txt" else parse_maze(HOLES)
    slip = 2 / 3 if case["slip"] == "2/3" else case["slip"]
    rewards = Rewards(step=0, goal=1, hole=0) if case["maze"] != "holes.txt" else Rewards(step=-1, goal=0, hole=-100)
    return build_mdp(maze, Dynamics(slip=slip), rewards)


def run_wall(config: Path, out: Path, code: Path | None, repeats: int) -> tuple[float, int]:
    """Best wall time of `mwurl run CONFIG --jobs 1`, and the steps the run took (from its manifest)."""
    import json

    env = {k: v for k, v in os.environ.items() if not k.startswith("MWURL_")}
    if code is not None:
        env["PYTHONPATH"] = str(code)
    best, steps = float("inf"), 0
    for _ in range(repeats + 1):  # the first also fills the kernel cache of `code`
        shutil.rmtree(out, ignore_errors=True)
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "mwurl_cli", "run", str(config), "--out", str(out), "--jobs", "1"],
            env=env,
            check=True,
            capture_output=True,
            cwd=out.parent,  # not ROOT: python -m puts the working directory first on the path
        )
        best = min(best, time.perf_counter() - start)
        (run_dir,) = list(out.iterdir())
        steps = sum(t["steps"] for t in json.loads((run_dir / "manifest.json").read_text())["tasks"].values())
    return best, steps


def kernel_rate(mdp, case: dict) -> float:
    """Steps per second of the Q-learning kernel alone, the same episodes in calls of 20,000."""
    agent = QLearning(
        mdp,
        QLearningParams(alpha=ALPHA, epsilon=EPSILON),
        Setting(case["gamma"], case["max_steps"], case["episodes"]),
        np.random.SeedSequence([0, 0]),
    )
    agent.run_episodes(0, 10)
    steps, start = 0, time.perf_counter()
    for first in range(0, case["episodes"], 20_000):
        steps += int(agent.run_episodes(first, min(20_000, case["episodes"] - first))["steps"].sum())
    return steps / (time.perf_counter() - start)


def c_rate(mdp, case: dict, folder: Path) -> float | None:
    """Steps per second of benchmarks/qlearning.c (cc -O2) on the same model, or None without a compiler."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    binary = folder / "qlearning"
    subprocess.run([cc, "-O2", "-o", str(binary), str(ROOT / "benchmarks" / "qlearning.c")], check=True)
    path = folder / "model.bin"
    with open(path, "wb") as f:
        f.write(np.array([mdp.n_states, mdp.n_actions, mdp.prob.shape[2], mdp.start], dtype=np.int64).tobytes())
        f.write(mdp.next_state.astype(np.int64).tobytes() + mdp.prob.tobytes() + mdp.reward.tobytes())
        f.write(mdp.terminal.astype(np.uint8).tobytes())
    args = [
        str(binary),
        str(path),
        str(case["episodes"]),
        str(ALPHA),
        str(case["gamma"]),
        str(EPSILON),
        str(case["max_steps"]),
    ]
    best = 0.0
    for _ in range(3):
        steps, seconds = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
        best = max(best, int(steps) / float(seconds))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="another checkout whose package to run side by side")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "holes.txt").write_text(HOLES)
        for name, case in CASES.items():
            config = folder / f"{name}.yaml"
            config.write_text(config_text(case, folder))
            mdp = model(case, folder)
            wall, steps = run_wall(config, folder / "out", None, args.repeats)
            one = folder / f"{name}-one.yaml"
            one.write_text(config_text({**case, "episodes": 1, "eval_every": 1}, folder))
            start_up, _ = run_wall(one, folder / "out", None, args.repeats)
            kernel, native = kernel_rate(mdp, case), c_rate(mdp, case, folder)
            line = (
                f"{name}: mwurl run {wall:.2f} s, {steps / wall / 1e6:.2f} M steps/s end to end; kernel alone "
                f"{kernel / 1e6:.2f} M steps/s (end to end {steps / wall / kernel:.2f}x of it)"
            )
            if native:
                line += f"; C -O2 {native / 1e6:.2f} M steps/s (end to end {steps / wall / native:.2f}x of it)"
            rest = steps / max(wall - start_up, 1e-9)
            line += (
                f"; a one-episode run (start-up, imports, numba's first call, the folder) {start_up:.2f} s, "
                f"the rest {rest / 1e6:.2f} M steps/s ({rest / kernel:.2f}x the kernel"
                + (f", {rest / native:.2f}x C)" if native else ")")
            )
            if args.baseline:
                before, _ = run_wall(config, folder / "out", args.baseline.resolve(), args.repeats)
                line += f"; baseline {before:.2f} s ({before / wall:.2f}x slower)"
            print(line, flush=True)


if __name__ == "__main__":
    main()
