"""The numbers contract: run every bundled config as a user does and print the SHA-256 of every CSV it writes.

    python benchmarks/config_hashes.py [--out FILE] [--against FILE] [--jobs N] [--only NAME ...]

Each config of configs/ (and configs/reproductions/) runs through `mwurl run --jobs N` into a temporary folder
(human-feedback.yaml rated by the simulated person, `--feedback oracle`). Every CSV of the results folder is hashed
as written, except summary.csv, hashed without its timing columns (`steps_per_second`, `wall_seconds`), which differ
from run to run. `--out` saves the hashes as JSON; `--against` compares them with a saved set, prints every file that
differs and exits 1 if any does. A refactor must change none of them.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: summary.csv's columns that measure the machine, not the method.
TIMING = ("steps_per_second", "wall_seconds")
#: Extra arguments a config needs to run without a person at the terminal.
EXTRA = {"human-feedback": ["--feedback", "oracle"]}


def mwurl() -> list[str]:
    exe = Path(sys.executable).with_name("mwurl")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "mwurl_cli"]


def digest(path: Path) -> str:
    """The file's SHA-256; summary.csv's without its timing columns."""
    if path.name != "summary.csv":
        return hashlib.sha256(path.read_bytes()).hexdigest()
    rows = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))
    keep = [i for i, name in enumerate(rows[0]) if name not in TIMING] if rows else []
    text = "\n".join(",".join(row[i] for i in keep) for row in rows)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def run_config(config: Path, jobs: int, tmp: Path) -> dict[str, str]:
    out = tmp / config.stem
    command = [*mwurl(), "run", str(config), "--out", str(out), "--jobs", str(jobs), *EXTRA.get(config.stem, [])]
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"{config}: exit {done.returncode}\n{done.stderr}")
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    return {f"{config.stem}/{p.name}": digest(p) for p in sorted(folder.glob("*.csv"))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="save the hashes here (JSON)")
    parser.add_argument("--against", type=Path, help="compare with hashes saved by --out")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--only", nargs="*", help="config names (stems) to run; default every bundled config")
    args = parser.parse_args()
    configs = sorted([*(ROOT / "configs").glob("*.yaml"), *(ROOT / "configs" / "reproductions").glob("*.yaml")])
    if args.only:
        configs = [c for c in configs if c.stem in args.only]
    hashes: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for config in configs:
            started = time.perf_counter()
            found = run_config(config, args.jobs, Path(tmp))
            hashes.update(found)
            print(f"{config.relative_to(ROOT)}: {len(found)} files, {time.perf_counter() - started:.1f} s", flush=True)
    for name, value in hashes.items():
        print(f"{value}  {name}")
    if args.out:
        args.out.write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
    if args.against:
        saved = json.loads(args.against.read_text())
        differ = sorted(k for k in saved.keys() & hashes.keys() if saved[k] != hashes[k])
        missing, new = sorted(saved.keys() - hashes.keys()), sorted(hashes.keys() - saved.keys())
        same = len(saved.keys() & hashes.keys()) - len(differ)
        print(f"\n{same} files identical, {len(differ)} differ, {len(missing)} missing, {len(new)} new")
        for name in differ:
            print(f"DIFFERS {name}")
        for name in missing:
            print(f"MISSING {name}")
        return 1 if differ or missing else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
