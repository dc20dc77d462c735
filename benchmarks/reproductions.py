"""The reproductions of configs/reproductions/: each config run through `mwurl run`, the book's measure taken from
its results folder, and the published number beside mwurl's with the tolerance it is held to (see
mwurl_cli.analysis.reproductions.Claim). Prints the tables of docs/reproductions.md; tests/test_reproductions.py
asserts every line holds.

    python benchmarks/reproductions.py [--out DIR] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from mwurl_cli.analysis.reproductions import Claim, Order, claim, episodes_within, online_return
from mwurl_cli.folder.results import read_csv
from mwurl_cli.model.maze import load_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy, optimal_values, uniform_policy

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs" / "reproductions"
WINDY = (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)
ALPHAS = [round(0.1 * k, 1) for k in range(1, 11)]
#: Figure 4.1's values at k = infinity, printed to whole numbers in the book.
#: A mean over many runs read off a figure whose grid lines are 25 apart, to a tenth of that.
READ = ("se", 2.5)
FIGURE_4_1 = [0, -14, -20, -22, -14, -18, -20, -20, -20, -20, -18, -14, -22, -20, -14, 0]


def cliff_walking(run: Path) -> list:
    """Figure 6.4 (100 runs): the online return, episodes 100-500, read off a figure with 25-unit grid lines."""
    late = online_return(run, 100, 500)
    return [
        claim("Fig. 6.4, Q-learning: online return, episodes 100-500", -50, late[(0, "q-learning", "cliff")], *READ),
        claim("Fig. 6.4, Sarsa: online return, episodes 100-500", -25, late[(0, "sarsa", "cliff")], *READ),
        Order(
            "Expected Sarsa's online return above Sarsa's (Fig. 6.3 at alpha 0.5)",
            late[(0, "expected-sarsa", "cliff")],
            late[(0, "sarsa", "cliff")],
        ),
    ]


def cliff_alpha(run: Path) -> list:
    """Figure 6.3 (no numbers in the text): the orderings the text states, at every alpha."""
    with open(run / "points.csv", newline="") as f:
        points = {(r["methods"], float(r[f"methods.{r['methods']}.alpha"])): int(r["point"]) for r in csv.DictReader(f)}
    interim, asymptotic = online_return(run, 0, 100), online_return(run, 100, 1000)

    def at(table, method, alpha):
        return table[(points[method, alpha], method, "cliff")]

    out = []
    for alpha in ALPHAS:
        for name, table in (("interim", interim), ("asymptotic", asymptotic)):
            sarsa, expected = at(table, "sarsa", alpha), at(table, "expected-sarsa", alpha)
            order = Order(f"Fig. 6.3 {name}, alpha {alpha}: Expected Sarsa not below Sarsa", expected, sarsa)
            out.append(order if order.holds else Order(order.what, expected, sarsa, "same"))
    out.append(
        Order(
            "Fig. 6.3 asymptotic: Expected Sarsa at alpha 1 as good as at alpha 0.5",
            at(asymptotic, "expected-sarsa", 1.0),
            at(asymptotic, "expected-sarsa", 0.5),
            "same",
        )
    )
    out.append(
        Order(
            "Fig. 6.3 asymptotic: Sarsa at alpha 0.1 above Sarsa at alpha 1",
            at(asymptotic, "sarsa", 0.1),
            at(asymptotic, "sarsa", 1.0),
        )
    )
    return out


def windy_gridworld(run: Path) -> list:
    """Example 6.5 (one run in the book): episodes completed by time step 8,000; the optimal episode."""
    done = episodes_within(run, 8000)[(0, "sarsa", "windy")]
    mdp = build_mdp(load_maze(ROOT / "mazes" / "windy.txt"), Dynamics(wind=WINDY), Rewards(step=-1, goal=-1))
    best = -optimal_values(mdp, 1.0, 200)[0][mdp.start]
    return [
        claim("Ex. 6.5, Sarsa: episodes completed by step 8,000 (the book: one run)", 170, done, "sd", 5),
        Claim("Ex. 6.5: steps of an optimal episode", 15, float(best), 0.0, "exact", 0.0, 0),
    ]


def windy_kings_moves(run: Path) -> list:
    """Exercises 6.9 and 6.10: the optima of the new dynamics (the text gives none; 7 is the known answer to 6.9)."""
    maze = load_maze(ROOT / "mazes" / "windy.txt")
    steps = {}
    for moves in ("four", "king", "king+stay"):
        for stochastic in (False, True):
            mdp = build_mdp(
                maze, Dynamics(wind=WINDY, moves=moves, stochastic_wind=stochastic), Rewards(step=-1, goal=-1)
            )
            steps[moves, stochastic] = float(-optimal_values(mdp, 1.0, 200)[0][mdp.start])
    late = online_return(run, 250, 300)[(0, "sarsa", "windy")]
    return [
        Claim("Ex. 6.9: optimal episode with king's moves (steps)", 7, steps["king", False], 0, "exact", 0, 0),
        Claim("Ex. 6.9: with a ninth move that stays (steps)", 7, steps["king+stay", False], 0, "exact", 0, 0),
        f"Ex. 6.10 (stochastic wind): optimal expected steps {steps['four', True]:.4f} with four moves, "
        f"{steps['king', True]:.4f} with king's moves (the book gives no value)",
        f"Sarsa with king's moves: online return over episodes 250-300 {late.mean:.2f} +- {late.se:.2f} "
        f"({len(late.per_seed)} seeds; the optimum is -7, epsilon-greedy exploration costs the rest)",
    ]


def gridworld4(run: Path) -> list:
    """Figure 4.1: the random policy's values, exact (whole numbers in the book)."""
    mdp = build_mdp(load_maze(ROOT / "mazes" / "gridworld4.txt"), rewards=Rewards(step=-1, goal=-1))
    values = evaluate_policy(mdp, uniform_policy(mdp), 1.0, 1000).values
    worst = int(np.argmax(np.abs(values - FIGURE_4_1)))
    return [
        Claim(
            f"Fig. 4.1: v_pi of the random policy, the cell farthest from the book's ({mdp.label(worst)})",
            FIGURE_4_1[worst],
            float(values[worst]),
            0.0,
            "exact",
            0.5,
            0,
        )
    ]


def mirror_descent(run: Path) -> list:
    """Theorem 16 at every update, on both mazes."""
    table = read_csv(run / "mirror.csv", kinds={"iteration": "int", "episode": "int"})
    over = int((table["gap"] > table["bound"]).sum())
    out = [Claim("AKLM Thm 16: updates whose gap exceeds the bound", 0, float(over), 0, "exact", 0, 0)]
    for maze in np.unique(table["maze"]):
        sel = (table["maze"] == maze) & (table["iteration"] == table["iteration"].max())
        out.append(
            f"mirror-descent on {maze}: gap after {table['iteration'].max()} updates {table['gap'][sel].max():.3g}"
        )
    return out


REPRODUCTIONS = {
    "cliff-walking": cliff_walking,
    "cliff-alpha": cliff_alpha,
    "windy-gridworld": windy_gridworld,
    "windy-kings-moves": windy_kings_moves,
    "gridworld4": gridworld4,
    "mirror-descent": mirror_descent,
}


def run_config(name: str, out: Path) -> Path:
    """`mwurl run` of configs/reproductions/NAME.yaml into out/NAME; the results folder."""
    exe = Path(sys.executable).with_name("mwurl")
    done = subprocess.run(
        [str(exe), "run", str(CONFIGS / f"{name}.yaml"), "--out", str(out / name), "--quiet"],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        sys.exit(f"mwurl run {name}: exit {done.returncode}\n{done.stderr}")
    return next((out / name).iterdir())


def row(line) -> str:
    if isinstance(line, str):
        return f"| {line} | | | | | |"
    if isinstance(line, Order):
        verdict = "holds" if line.holds else "FAILS"
        kind = "difference within" if line.kind == "same" else "difference above"
        return (
            f"| {line.what} | (the text) | {line.difference:+.2f} | {len(line.better.per_seed)} | "
            f"{kind} {line.tolerance:.2f} (3 SE) | {verdict} |"
        )
    spread = {"se": f"3 SE ({line.spread:.2f})", "sd": f"3 SD ({line.spread:.2f})", "exact": "exact"}[line.kind]
    reading = f" + {line.reading:g} reading" if line.reading else ""
    return (
        f"| {line.what} | {line.published:g} | {line.mwurl:.4g} | {line.seeds or '-'} | "
        f"{line.tolerance:.3g} = {spread}{reading} | {'holds' if line.holds else 'FAILS'} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="keep the results folders here (default: a temporary folder)")
    parser.add_argument("--only", nargs="*", choices=list(REPRODUCTIONS), default=list(REPRODUCTIONS))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        for name in args.only:
            lines = REPRODUCTIONS[name](run_config(name, out))
            print(f"\n{name}\n\n| claim | published | mwurl | seeds | tolerance | |\n|---|---|---|---|---|---|")
            for line in lines:
                print(row(line), flush=True)


if __name__ == "__main__":
    main()
