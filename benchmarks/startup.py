"""What a command costs before it does its work: `mwurl --help`, and `mwurl run` of one episode (Q-learning on the
10x10 maze, one seed), piece by piece and side by side with another checkout.

    python benchmarks/startup.py [--repeats 9] [--baseline DIR [--baseline-python PYTHON]]

Each command runs `--repeats` times, alternating with the baseline's (through PYTHONPATH and -P, from a folder of
its own; with --baseline-python, by that interpreter: the baseline's own environment, its dependencies' versions
included), with bytecode compiled for both and numba's cache warm; printed: the median and quartiles of the wall
times, their ratio, and the floors beneath them measured the same way: the interpreter alone, `import numpy`,
`import numba`, and numba's first cached kernel in a process (its target's registries are set up then, once per
process). Then the one-episode run's imports by top-level package (`python -X importtime`, self times) and its
kernels' loading from the cache (the manifest's `kernels.seconds`).
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ONE = "name: one\nmazes: [{maze}]\nepisodes: 1\nseeds: 1\nmethods:\n  q-learning: {{}}\n"
FLOORS = {
    "python alone": "pass",
    "import numpy": "import numpy",
    "import numba": "import numba",
    "numba's first cached kernel": "import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\nf(1)",
}


#: The interpreter the baseline runs with (--baseline-python; default this one).
BASELINE_PYTHON = {"python": sys.executable}


def argv(code: Path | None, *args: str) -> tuple[list[str], dict[str, str]]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE",) and not k.startswith("MWURL_")}
    if code is None:
        exe = Path(sys.executable).with_name("mwurl")
        return [
            str(exe) if exe.exists() else sys.executable,
            *([] if exe.exists() else ["-m", "mwurl_cli"]),
            *args,
        ], env
    return [BASELINE_PYTHON["python"], "-P", "-m", "mwurl_cli", *args], {**env, "PYTHONPATH": str(code)}


def wall(cmd: list[str], env: dict[str, str], cwd: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - t0


def quartiles(xs: list[float]) -> str:
    q = statistics.quantiles(xs, n=4) if len(xs) > 1 else [xs[0]] * 3
    return f"{q[1]:.3f} s ({q[0]:.3f}-{q[2]:.3f})"


def side_by_side(name: str, args: list[str], trees: dict[str, Path | None], repeats: int, tmp: Path) -> None:
    times: dict[str, list[float]] = defaultdict(list)
    for i in range(repeats + 1):  # the first of each fills numba's cache and the file cache: not counted
        for label, code in trees.items():
            cmd, env = argv(code, *[a.replace("OUT", str(tmp / f"{label}-{i}")) for a in args])
            took = wall(cmd, env, tmp)
            if i:
                times[label].append(took)
    line = f"{name:28s}" + "".join(f"{label}: {quartiles(t)}   " for label, t in times.items())
    if len(times) == 2:
        a, b = (statistics.median(t) for t in times.values())
        line += f"ratio {a / b:.2f}"
    print(line, flush=True)


def floors(repeats: int, tmp: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["NUMBA_CACHE_DIR"] = str(tmp / "floor-cache")
    for name, code in FLOORS.items():
        script = tmp / "floor.py"
        script.write_text(code + "\n")
        times = [wall([sys.executable, str(script)], env, tmp) for _ in range(repeats + 1)][1:]
        print(f"floor: {name:28s} {quartiles(times)}", flush=True)


def breakdown(tmp: Path, config: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE" and not k.startswith("MWURL_")}
    cmd = [sys.executable, "-X", "importtime", "-m", "mwurl_cli", "run", str(config), "--out", str(tmp / "imports")]
    done = subprocess.run([*cmd, "--quiet"], env=env, cwd=tmp, capture_output=True, text=True, check=True)
    by = defaultdict(float)
    for line in done.stderr.splitlines():
        if line.startswith("import time:") and "|" in line and "self" not in line:
            self_us, _, name = (x.strip() for x in line.removeprefix("import time:").split("|"))
            parts = name.split(".")
            by[".".join(parts[:2]) if parts[0] == "mwurl_cli" else parts[0]] += float(self_us) / 1e6
    top = sorted(by.items(), key=lambda kv: -kv[1])
    print(
        f"imports of the one-episode run: {sum(by.values()):.3f} s in all; "
        + ", ".join(f"{k} {v:.3f}" for k, v in top[:12])
    )
    (folder,) = (tmp / "imports").iterdir()
    kernels = json.loads((folder / "manifest.json").read_text()).get("kernels", {})
    print(
        f"kernels loaded from the cache in the one-episode run: {kernels.get('seconds', 0):.3f} s "
        f"(compiling {kernels.get('compile_seconds', 0):.3f} s)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--baseline", type=Path, help="another checkout, measured the same way")
    parser.add_argument("--baseline-python", help="the interpreter of the baseline's own environment")
    args = parser.parse_args()
    if args.baseline_python:
        BASELINE_PYTHON["python"] = args.baseline_python
    trees: dict[str, Path | None] = {"mwurl": None}
    if args.baseline:
        trees["baseline"] = args.baseline.resolve()
    for code in (ROOT, *(t for t in trees.values() if t)):
        compileall.compile_dir(str(code / "mwurl_cli"), quiet=1)
    with tempfile.TemporaryDirectory(prefix="mwurl-startup-") as tmp:
        tmp = Path(tmp)
        config = tmp / "one.yaml"
        config.write_text(ONE.format(maze=ROOT / "mazes" / "maze10.txt"))
        side_by_side("mwurl --help", ["--help"], trees, args.repeats, tmp)
        side_by_side(
            "a one-episode mwurl run", ["run", str(config), "--out", "OUT", "--quiet"], trees, args.repeats, tmp
        )
        floors(args.repeats, tmp)
        breakdown(tmp, config)


if __name__ == "__main__":
    main()
