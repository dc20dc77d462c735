"""The interruption harness: a real `mwurl run` (or `compare`) stopped by a seeded schedule of signals, resumed,
and compared byte for byte with a run that was never stopped.

Used by tests/test_interruptions.py (a small schedule, in CI) and benchmarks/interruptions.py (the long one, run
before a change to the runner is called done). Everything runs at the default checkpoint period and chunk length:
most tasks here end before their first checkpoint, the policy-experts tasks after one or two.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import time
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

from commands import mwurl_command, wait_until

ROOT = Path(__file__).resolve().parent.parent

#: Five methods (reward-experts rated by the simulated person), two seeds; about 6 s with --jobs 1 on 2 cores.
CONFIG = f"""\
name: harness
mazes: [{ROOT}/mazes/four-rooms.txt]
dynamics: {{slip: 0.1}}
rewards: {{step: -1, goal: 0}}
episodes: 2500
max_steps: 150
seeds: 2
eval_every: 50
methods:
  q-learning: {{alpha: 0.5}}
  policy-experts: {{update: exp, signal: q-pi}}
  grid-experts: {{}}
  reward-experts: {{feedback_every: 20, feedback: oracle}}
  actor-critic: {{}}
"""
COMPARED = (
    "episodes.csv",
    "evals.csv",
    "experts.csv",
    "feedback.csv",
    "diagnostics.csv",
    "policies.csv",
    "config.yaml",
)
SIGNALS = ("SIGINT", "SIGINT-twice", "SIGTERM", "SIGKILL")
EXPECTED_CODE = {"SIGINT": 130, "SIGINT-twice": 130, "SIGTERM": 143, "SIGKILL": -signal.SIGKILL}


def files(run_dir: Path) -> dict[str, bytes]:
    return {name: (run_dir / name).read_bytes() for name in COMPARED if (run_dir / name).exists()}


@dataclass
class Trial:
    """One interruption: which signal, when (seconds after start), with how many jobs, of which command."""

    signal: str
    delay: float
    jobs: int
    command: str  # "run" or "compare"


@dataclass
class Outcome:
    trial: Trial
    moment: str
    code: int
    seconds_to_exit: float
    problem: str | None  # None when every promise held


def schedule(seed: int, n: int, wall: dict[str, float]) -> list[Trial]:
    """n trials drawn from `seed`: every signal, --jobs 1 and 2, run and compare, and moments spread over start-up
    (from PYTHON_START to 0.4 s), the tasks, and the tail (the final sort, the summary and compare's figures)."""
    rng = random.Random(seed)
    trials = []
    for i in range(n):
        sig = SIGNALS[i % len(SIGNALS)]
        jobs = 1 + (i // len(SIGNALS)) % 2
        command = "compare" if rng.random() < 0.25 else "run"
        total = wall[f"{command}-{jobs}"]
        where = rng.random()
        delay = (
            rng.uniform(PYTHON_START, 0.4)
            if where < 0.15
            else rng.uniform(max(0.0, total - 1.2), total)
            if where > 0.75
            else rng.uniform(0.4, total)
        )
        trials.append(Trial(sig, round(delay, 3), jobs, command))
    return trials


def measure_walls(config: Path, base: Path, needed: set[str]) -> tuple[dict[str, float], Path]:
    """Wall seconds of an uninterrupted run and compare with --jobs 1 and 2 (those `needed`: "run-1", ...); the
    reference folder."""
    wall, reference = {}, None
    for command in ("run", "compare"):
        for jobs in (1, 2):
            if f"{command}-{jobs}" not in needed:
                continue
            out = base / f"ref-{command}-{jobs}"
            t0 = time.perf_counter()
            subprocess.run(
                [*mwurl_command(), command, str(config), "--out", str(out), "--jobs", str(jobs)],
                check=True,
                capture_output=True,
                env=_env(),
            )
            wall[f"{command}-{jobs}"] = time.perf_counter() - t0
            reference = reference or next(out.iterdir())
    return wall, reference


#: How long a stopped command may take to end before it counts as a hang (the test's bound; the benchmark also
#: holds it to `exit_within`, a promise about latency that a busy machine may not keep).
HANG = 300


def run_trial(
    trial: Trial,
    config: Path,
    out: Path,
    reference: dict[str, bytes],
    index: int = 0,
    exit_within: float | None = None,
) -> Outcome:
    """Start, stop, check the stop, resume, compare."""
    proc = subprocess.Popen(
        [*mwurl_command(), trial.command, str(config), "--out", str(out), "--jobs", str(trial.jobs)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=_env(),
    )
    try:
        return _stop_and_check(trial, proc, out, reference, index, exit_within)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever happened, nothing of the trial is left running
        except (ProcessLookupError, PermissionError):
            pass
        proc.wait()


def _stop_and_check(trial, proc, out, reference, index, exit_within) -> Outcome:
    """The signal at the trial's seeded moment, then the stop, the resume and the files checked."""
    time.sleep(trial.delay)  # the seeded moment itself: these trials are meant to land anywhere
    moment = _moment(out, proc)
    sent = time.perf_counter()
    if proc.poll() is None:
        for k in range(2 if trial.signal == "SIGINT-twice" else 1):
            if k:
                time.sleep(random.Random(index).uniform(0.05, 0.3))
            _send(proc, trial.signal.removesuffix("-twice"))
    try:
        _, err = proc.communicate(timeout=HANG)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return Outcome(trial, moment, 0, HANG, f"did not exit within {HANG} s of the signal")
    took = time.perf_counter() - sent
    if proc.returncode == 0:
        moment = "after the work (the signal came as the command ended)"
    outcome = Outcome(trial, moment, proc.returncode, took, None)
    late = exit_within is not None and proc.returncode != 0 and took > exit_within
    problem = f"took {took:.2f} s to exit (at most {exit_within})" if late else None
    outcome.problem = problem or _check_stop(trial, proc, err) or _resume_and_compare(trial, out, reference)
    return outcome


#: Seconds from exec to mwurl's signal handlers: Python's own start-up (`site` and the .pth files of the
#: environment: 37 ms on the development machine, 15 of them an editable install's finder), before any code of
#: mwurl runs; a signal then gets Python's default behaviour. The schedule starts after it.
PYTHON_START = 0.06


def _moment(out: Path, proc: subprocess.Popen) -> str:
    """Where the run is, read off its folder just before the signal."""
    if proc.poll() is not None:
        return "after exit"
    folders = [p for p in out.glob("*") if not p.name.startswith(".")] if out.is_dir() else []
    if not folders:
        return "start-up"
    try:
        manifest = json.loads((folders[0] / "manifest.json").read_text())
    except (OSError, ValueError):
        return "start-up"
    if manifest.get("status") == "complete":
        return "summary and figures"
    if len(manifest.get("tasks", {})) == 10:
        return "final sort"
    episodes = folders[0] / "episodes.csv"
    if not episodes.exists() or episodes.stat().st_size < 100:
        return "first kernel calls"
    return "checkpointed tasks" if list((folders[0] / "checkpoints").glob("*.ckpt")) else "tasks"


def _send(proc: subprocess.Popen, name: str) -> None:
    try:
        os.kill(proc.pid, getattr(signal, name))
    except ProcessLookupError:
        pass


def _check_stop(trial: Trial, proc: subprocess.Popen, err: str) -> str | None:
    if proc.returncode == 0:
        return None  # the signal came after the command had finished: nothing to check but the files
    want = EXPECTED_CODE[trial.signal]
    if proc.returncode != want:
        return f"exit code {proc.returncode}, expected {want}; stderr: {err[-500:]!r}"
    if "Traceback" in err or "Exception ignored" in err:
        return f"a traceback: {err[-800:]!r}"
    if trial.signal != "SIGKILL":
        said = [line for line in err.splitlines() if line.strip() and not line.startswith("[")]
        if len(said) != 1 or not said[0].startswith("interrupted"):
            return f"expected one 'interrupted' line, got {said!r}"
    try:  # an event waited for: the session empty
        wait_until(lambda: not _alive_in_session(proc.pid), "the run's session empties", HANG)
    except AssertionError:
        return f"processes of the run outlived it: {_alive_in_session(proc.pid)}"
    return None


def _alive_in_session(sid: int) -> list[str]:
    """Processes still running (not zombies) in the run's session."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            alive.append(stat.parent.name)
    return alive


def _resume_and_compare(trial: Trial, out: Path, reference: dict[str, bytes]) -> str | None:
    folders = [p for p in out.glob("*") if not p.name.startswith(".")] if out.is_dir() else []
    if not folders:
        return None  # stopped before the folder appeared: nothing was written, as promised
    if len(folders) != 1:
        return f"{len(folders)} folders in {out}"
    run_dir = folders[0]
    manifest = run_dir / "manifest.json"
    if not manifest.exists():
        return f"{run_dir} has no manifest: neither absent nor resumable"
    if json.loads(manifest.read_text())["status"] != "complete":
        done = subprocess.run(
            [*mwurl_command(), "resume", str(run_dir), "--jobs", str(trial.jobs)],
            capture_output=True,
            text=True,
            timeout=120,
            env=_env(),
        )
        if done.returncode != 0:
            return f"resume exited {done.returncode}: {done.stderr[-600:]!r}"
    check = subprocess.run([*mwurl_command(), "check", str(run_dir)], capture_output=True, text=True, env=_env())
    if check.returncode != 0:
        return f"check after resume exited {check.returncode}: {check.stdout}{check.stderr}"
    got = files(run_dir)
    differ = [name for name in reference if got.get(name) != reference[name]]
    return f"files differ from the uninterrupted run: {differ}" if differ else None


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MWURL_")}  # the defaults users get
    return {**env, "COLUMNS": "200"}


def run_schedule(seed: int, n: int, base: Path, log=print, exit_within: float | None = None) -> list[Outcome]:
    """Run n seeded trials in `base`; returns every outcome (the caller asserts none has a problem)."""
    config = base / "harness.yaml"
    config.write_text(CONFIG)
    # The commands and jobs of the trials do not depend on the walls (one draw each whatever the bounds): measure
    # only the ones the schedule uses.
    needed = {f"{t.command}-{t.jobs}" for t in schedule(seed, n, defaultdict(lambda: 1.0))}
    wall, ref_dir = measure_walls(config, base, needed)
    reference = files(ref_dir)
    outcomes = []
    for i, trial in enumerate(schedule(seed, n, wall)):
        outcome = run_trial(trial, config, base / f"trial-{i}", reference, seed * 100_000 + i, exit_within)
        outcomes.append(outcome)
        log(
            f"[{i + 1}/{n}] {trial.signal:12} jobs {trial.jobs} {trial.command:7} at {trial.delay:6.3f} s "
            f"({outcome.moment}): exit {outcome.code} in {outcome.seconds_to_exit:.2f} s: "
            f"{outcome.problem or 'ok'}  (replay: seed {seed}, trial {i})"
        )
    return outcomes


def counts(outcomes: list[Outcome]) -> Counter:
    """Trials per (signal, moment)."""
    return Counter((o.trial.signal, o.moment) for o in outcomes)


# --- signals during the readers and writers beside a run ----------------------------------------------------------

#: The commands of a readers round, each on a finished folder (status --watch on a copy that reads as running).
READERS = ("report", "plot", "compare", "export", "watch")
#: What a reader may add to a folder (whole files only): everything else must stay byte for byte.
READER_OUTPUTS = ("report.html", "summary.csv", "plots/", "parquet/")


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def run_readers(seed: int, n: int, base: Path, log=print) -> list[str]:
    """n seeded signals (SIGINT, two SIGINTs, SIGTERM) at seeded moments of report, plot, compare, export and
    status --watch on copies of one finished folder; the problems found, one line each. Each command must end
    with 0 (it finished first) or the signal's code, print at most one line and no traceback, and leave its folder
    as it was but for whole files of its own (READER_OUTPUTS), with no temporary file and `mwurl check` exit 0."""
    config = base / "readers.yaml"
    config.write_text(CONFIG.replace("episodes: 2500", "episodes: 300"))
    subprocess.run([*mwurl_command(), "run", str(config), "--out", str(base / "made")], check=True, capture_output=True)
    (made,) = (base / "made").iterdir()
    rng, problems = random.Random(seed), []
    for i in range(n):
        command, sig = READERS[i % len(READERS)], ("SIGINT", "SIGINT-twice", "SIGTERM")[rng.randrange(3)]
        folder = base / f"reader-{i}"
        subprocess.run(["cp", "-r", str(made), str(folder)], check=True)
        if command == "watch":
            _reads_as_running(folder)
        reference = snapshot(folder)
        code, problem = _reader_trial(command, sig, folder, rng.uniform(0.05, 2.5), i)
        problem = problem or _reader_left(folder, reference)
        log(f"[reader {i + 1}/{n}] {sig:12} {command:8}: exit {code}, {problem or 'ok'}  (seed {seed}, trial {i})")
        if problem:
            problems.append(f"{command} {sig} (seed {seed}, trial {i}): {problem}")
    return problems


def _reader_trial(command: str, sig: str, folder: Path, delay: float, index: int) -> tuple[int | None, str | None]:
    """The command started, signalled after `delay`: (its exit code, the problem with its stop or None)."""
    args = {"watch": ["status", str(folder), "--watch"]}.get(command)
    proc = subprocess.Popen(
        [*mwurl_command(), *(args or [command, str(folder)])],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=_env(),
    )
    try:
        time.sleep(delay)  # a seeded moment of the command
        for k in range(2 if sig == "SIGINT-twice" else 1):
            if k:
                time.sleep(random.Random(index).uniform(0.05, 0.3))
            _send(proc, sig.removesuffix("-twice"))
        try:
            _, err = proc.communicate(timeout=HANG)
        except subprocess.TimeoutExpired:
            return None, f"did not exit within {HANG} s of the signal"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        proc.wait()
    said = [line for line in err.splitlines() if line.strip() and not line.startswith(("note:", "["))]
    if proc.returncode not in (0, EXPECTED_CODE[sig]):
        return proc.returncode, f"exit code {proc.returncode}, expected 0 or {EXPECTED_CODE[sig]}: {err[-400:]!r}"
    if "Traceback" in err or "Exception ignored" in err or len(said) > 1:
        return proc.returncode, f"expected at most one line, got {said!r}"
    return proc.returncode, None


def _reads_as_running(folder: Path) -> None:
    """The copy's manifest says running and its record is fresh, from a host this machine cannot see: status
    --watch follows it until a signal ends the watch."""
    import socket

    from mwurl_cli.folder.manifest import write_manifest

    manifest = json.loads((folder / "manifest.json").read_text())
    write_manifest(folder, {**manifest, "status": "running"})
    record = {"format": 1, "pid": 1, "host": f"not-{socket.gethostname()}", "updated": time.time() + 3600}
    (folder / "progress.json").write_text(json.dumps({**record, "status": "running"}))


def _reader_left(folder: Path, reference: dict[str, bytes]) -> str | None:
    """The folder as the reader left it: its own files as they were, nothing half written."""
    now = snapshot(folder)
    changed = [
        name
        for name in set(reference) | set(now)
        if reference.get(name) != now.get(name) and not name.startswith(READER_OUTPUTS)
    ]
    if changed:
        return f"changed: {sorted(changed)}"
    if any(".tmp" in name for name in now):
        return f"a temporary file was left: {[n for n in now if '.tmp' in n]}"
    if "manifest.json" in now and json.loads(now["manifest.json"]).get("status") == "running":
        from mwurl_cli.folder.manifest import write_manifest

        write_manifest(folder, {**json.loads(now["manifest.json"]), "status": "complete"})  # the watch's copy
    done = subprocess.run([*mwurl_command(), "check", str(folder)], capture_output=True, text=True, env=_env())
    return None if done.returncode == 0 else f"check exited {done.returncode}: {done.stdout}{done.stderr}"
