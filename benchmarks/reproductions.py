"""The reproductions of configs/reproductions/: each config run through `mwurl run`, its claims (the config's
`claims:` block) measured on its results folder as `mwurl compare` measures them, and printed as the tables of
docs/reproductions.md, with the figures the doc states beside them that no claim holds (the optima of the
exercises under both border rules, the cliff's clipped means, Figure 4.1's farthest cell, mirror descent's last
gaps). tests/test_reproductions.py asserts every claim holds.

    python benchmarks/reproductions.py [--out DIR] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from mwurl_cli.analysis.reproductions import Measured, measure_claims
from mwurl_cli.config.load import load_config
from mwurl_cli.folder.csvs import read_csv
from mwurl_cli.folder.results import load_run, task_rows
from mwurl_cli.methods import column_kinds
from mwurl_cli.model.maze import load_maze
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy, optimal_values, uniform_policy

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs" / "reproductions"
WINDY = (0, 0, 0, 1, 1, 1, 2, 2, 1, 0)
#: Figure 4.1's values at k = infinity, printed to whole numbers in the book.
FIGURE_4_1 = [0, -14, -20, -22, -14, -18, -20, -20, -20, -20, -18, -14, -22, -20, -14, 0]


def cliff_walking(run: Path) -> list[str]:
    """The cliff's online returns as the book's figure would show them: each episode's return clipped at -100 (the
    bottom of its frame), and the share of episodes below it."""
    table = read_csv(run / "episodes.csv")
    lines = []
    for method, rows in ((k[0], r) for k, r in task_rows(table, ("method",)).items()):
        per_seed = task_rows({c: v[rows] for c, v in table.items()}, ("seed",))
        returns = np.array([table["return"][rows][r][100:500] for r in per_seed.values()])
        clipped = np.maximum(returns, -100).mean(axis=1)
        lines.append(
            f"{method}: episodes 100-500, mean {returns.mean():.2f}; each episode clipped at -100 "
            f"{clipped.mean():.2f} +- {clipped.std(ddof=1) / np.sqrt(len(clipped)):.2f}; "
            f"{100 * (returns < -100).mean():.1f}% of episodes below -100"
        )
    return lines


def windy_kings_moves(run: Path) -> list[str]:
    """Exercises 6.9 and 6.10: the optima of every dynamics, under both border rules (the book gives none)."""
    maze, lines = load_maze(ROOT / "mazes" / "windy.txt"), []
    for moves in ("four", "king", "king+stay"):
        for stochastic in (False, True):
            steps = {}
            for border in ("bump", "clip"):
                dynamics = Dynamics(wind=WINDY, moves=moves, stochastic_wind=stochastic, wind_border=border)
                mdp = build_mdp(maze, dynamics, Rewards(step=-1, goal=-1))
                steps[border] = -optimal_values(mdp, 1.0, 200)[0][mdp.start]
            wind = "stochastic wind" if stochastic else "wind"
            lines.append(
                f"{moves} moves, {wind}: optimal (expected) steps {steps['bump']:.4f} (bump), "
                f"{steps['clip']:.4f} (clip)"
            )
    return lines


def gridworld4(run: Path) -> list[str]:
    """Figure 4.1: the random policy's values, exact, against the book's whole numbers in every cell."""
    mdp = build_mdp(load_maze(ROOT / "mazes" / "gridworld4.txt"), rewards=Rewards(step=-1, goal=-1))
    values = evaluate_policy(mdp, uniform_policy(mdp), 1.0, 1000).values
    worst = int(np.argmax(np.abs(values - FIGURE_4_1)))
    return [
        f"Fig. 4.1: the cell farthest from the book's whole numbers, {mdp.label(worst)}: {values[worst]:.9f} "
        f"against {FIGURE_4_1[worst]}"
    ]


def mirror_descent(run: Path) -> list[str]:
    table = read_csv(run / "mirror.csv", kinds=column_kinds()["mirror.csv"])
    last = table["iteration"] == table["iteration"].max()
    return [
        f"mirror-descent on {maze}: gap after {table['iteration'].max()} updates "
        f"{table['gap'][last & (table['maze'] == maze)].max():.3g}"
        for maze in np.unique(table["maze"])
    ]


EXTRAS = {
    "cliff-walking": cliff_walking,
    "cliff-alpha": lambda run: [],
    "windy-gridworld": lambda run: [],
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


def claims_of(name: str, run: Path) -> list[Measured]:
    """The config's claims measured on its folder, as `mwurl compare` measures them."""
    return measure_claims(
        load_run(run, column_kinds()), [dict(c) for c in load_config(CONFIGS / f"{name}.yaml").claims]
    )


def row(m: Measured) -> str:
    verdict = "holds" if m.holds else "FAILS"
    spread = f" +- {m.spread:.2g}" if m.spread else ""
    value = f"{m.value:+.4g}" if "than" in m.claim else f"{m.value:.4g}"
    return (
        f"| {m.claim['what']} | {m.claim['source']} | {m.published} | {value}{spread} | {m.seeds or '-'} | "
        f"{m.rule} | {verdict} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="keep the results folders here (default: a temporary folder)")
    parser.add_argument("--only", nargs="*", choices=list(EXTRAS), default=list(EXTRAS))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        for name in args.only:
            run = run_config(name, out)
            print(f"\n{name}\n\n| claim | source | published | mwurl | seeds | rule | |\n|---|---|---|---|---|---|---|")
            for m in claims_of(name, run):
                print(row(m), flush=True)
            for line in EXTRAS[name](run):
                print(f"- {line}", flush=True)


if __name__ == "__main__":
    main()
