"""What `mwurl compare` costs with its figures and without (`--no-plots`), on a folder of 1 million episode rows
(Q-learning on FrozenLake 8x8, 4 seeds x 250,000 episodes; target: under 3 s with figures) and on the quickstart's
folder (targets: with figures at most 2.5x --no-plots; `mwurl report` of the folder whose figures are drawn at most
1 s more than --no-plots). Each folder is made first by `mwurl run`; each command is a process of its own, best of
--repeats, alternating. Nothing here is a test: it prints figures.

    python benchmarks/compare_figures.py [--repeats 3] [--episodes 250000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LARGE = """\
name: large
mazes: [{root}/mazes/frozenlake8.txt]
dynamics: {{slip: 2/3}}
rewards: {{step: 0, goal: 1, hole: 0}}
gamma: 0.99
episodes: {episodes}
max_steps: 100
seeds: 4
eval_every: {{log: 50}}
methods:
  q-learning: {{alpha: 0.1, epsilon: 0.1}}
"""


def mwurl(*args: str) -> float:
    exe = Path(sys.executable).with_name("mwurl")
    t = time.perf_counter()
    subprocess.run([str(exe), *args], check=True, capture_output=True)
    return time.perf_counter() - t


def compare(folder: Path, repeats: int) -> tuple[float, float, float]:
    """Best wall seconds of compare with figures, with --no-plots, and of the report (its figures drawn by the
    compare before it), alternating."""
    with_figures, without, report = [], [], []
    for _ in range(repeats):
        with_figures.append(mwurl("compare", str(folder)))
        without.append(mwurl("compare", str(folder), "--no-plots"))
        report.append(mwurl("report", str(folder), "--out", str(folder.parent / "report.html")))
    return min(with_figures), min(without), min(report)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=250_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "large.yaml"
        config.write_text(LARGE.format(root=ROOT, episodes=args.episodes))
        made = mwurl("run", str(config), "--out", f"{tmp}/large", "--jobs", "2")
        mwurl("run", str(ROOT / "configs" / "quickstart.yaml"), "--out", f"{tmp}/quick", "--jobs", "2")
        for name in ("large", "quick"):
            (folder,) = list(Path(tmp, name).iterdir())
            rows = sum(1 for _ in open(folder / "episodes.csv")) - 1
            shown, bare, report = compare(folder, args.repeats)
            extra = f" (made in {made:.1f} s)" if name == "large" else ""
            print(
                f"{name}: {rows:,} episode rows{extra}; compare with figures {shown:.2f} s, --no-plots {bare:.2f} s, "
                f"the figures {shown - bare:.2f} s ({shown / bare:.1f}x); report {report:.2f} s "
                f"({report - bare:+.2f} s over --no-plots)",
                flush=True,
            )


if __name__ == "__main__":
    main()
