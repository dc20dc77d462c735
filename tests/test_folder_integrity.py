"""A results folder that cannot be corrupted: one owner, a checked identity, every row accounted for, bounded input.

Every refusal is one `error:` line naming the file (and line, where there is one), exit code 2, and not a byte
of the folder changed.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest
from commands import cli, refused
from conftest import ROOT, THREE_METHODS, mwurl_command, write
from folders import finished
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from interruptions import files

from mwurl_cli.config.load import load_config
from mwurl_cli.config.plan import load_run_config, make_plan
from mwurl_cli.folder.checkpoints import checkpoint_path
from mwurl_cli.folder.csvs import CsvLog
from mwurl_cli.folder.lock import LOCK, FolderLock
from mwurl_cli.folder.manifest import manifest_checksum
from mwurl_cli.methods.feedback import parse_rating
from mwurl_cli.run import runner
from mwurl_cli.run.runner import Interrupted, RunOptions, resume_experiment, run_experiment
from mwurl_cli.run.task_loop import Pace

#: How this process handled SIGINT and SIGTERM before any test here ran (a shell runs a background job with SIGINT
#: ignored): the tests must leave them so.
SIGINT_AT_IMPORT, SIGTERM_AT_IMPORT = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)

ENV = {**{k: v for k, v in os.environ.items() if not k.startswith("MWURL_")}, "COLUMNS": "200"}

CONFIG = THREE_METHODS.format(name="folder")


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_refused_untouched(folder: Path, args: list, *words: str) -> None:
    """`mwurl ARGS` and `mwurl check FOLDER` both refuse with one line holding `words`; no byte of FOLDER changes."""
    before = snapshot(folder)
    for command in (args, ["check", folder]):
        line = refused(cli(*command), *words)
        assert all(w in line for w in words)
    assert snapshot(folder) == before


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A config, its uninterrupted run, and the same run stopped in its fourth task with checkpoints written."""
    base = tmp_path_factory.mktemp("folders")
    config = write(base / "folder.yaml", CONFIG)
    whole = run_experiment(load_config(config), base / "whole", RunOptions(jobs=1)).run_dir
    seen = [0]

    def stop(task, kind, n):
        seen[0] += n
        if seen[0] > 1000:
            raise KeyboardInterrupt

    every = Pace(checkpoint_seconds=0.0)  # a checkpoint after every chunk; tests/test_interruptions.py runs the default
    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(config), base / "stopped", RunOptions(jobs=1, progress=stop, pace=every))
    assert list((e.value.run_dir / "checkpoints").glob("*.ckpt"))
    return config, whole, e.value.run_dir


@pytest.fixture
def complete(made, tmp_path) -> Path:
    return Path(shutil.copytree(made[1], tmp_path / "complete"))


@pytest.fixture
def stopped(made, tmp_path) -> Path:
    return Path(shutil.copytree(made[2], tmp_path / "stopped"))


@pytest.mark.slow
def test_the_stopped_fixture_resumes_exactly(made, stopped):
    resume_experiment(stopped, RunOptions(jobs=1))
    assert files(stopped) == files(made[1])


# --- 1. one owner -----------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_folder_has_one_owner_and_a_killed_owner_leaves_no_claim(tmp_path, spawn):
    config = write(tmp_path / "run.yaml", CONFIG)
    held = {**ENV, "MWURL_TEST_HOLD": "folder made"}  # the owner holds there, its lock taken, until its signal comes
    process = spawn("run", config, "--out", tmp_path / "out", "--jobs", "1", env=held)
    process.wait_for("moment: folder made")
    (run_dir,) = list((tmp_path / "out").glob("folder-*"))
    for args in (["resume"], ["compare"], ["check"]):
        other = subprocess.run([*mwurl_command(), *args, str(run_dir)], capture_output=True, text=True, env=ENV)
        assert other.returncode == 2, other.stderr
        assert f"in use by another mwurl (pid {process.popen.pid} on " in other.stderr
        assert "Traceback" not in other.stderr
    process.signal(signal.SIGKILL)
    process.finish()
    assert (run_dir / LOCK).exists()  # the stale lock file of the killed owner
    assert cli("check", run_dir).exit_code == 1
    done = subprocess.run([*mwurl_command(), "resume", str(run_dir)], capture_output=True, text=True, env=ENV)
    assert done.returncode == 0, done.stderr
    assert cli("check", run_dir).exit_code == 0 and not (run_dir / LOCK).exists()


@pytest.mark.slow
def test_two_resumes_at_once_one_runs_the_other_is_refused(made, stopped, spawn):
    before = snapshot(stopped)
    with FolderLock(stopped, "mwurl run --resume (held by the test)"):
        other = subprocess.run(
            [*mwurl_command(), "resume", str(stopped), "--jobs", "1"], capture_output=True, text=True, env=ENV
        )
    assert other.returncode == 2 and f"in use by another mwurl (pid {os.getpid()} on " in other.stderr, other.stderr
    assert "Traceback" not in other.stderr and snapshot(stopped) == before
    # Started together, either the second finds the folder owned or (when the first is that quick) complete.
    procs = [spawn("resume", stopped, "--jobs", "1", env=ENV) for _ in range(2)]
    results = [(code, err) for code, _, err in (p.finish() for p in procs)]
    assert sorted(code for code, _ in results) == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    assert "in use by another mwurl" in loser or "already complete; nothing to resume" in loser, loser
    assert files(stopped) == files(made[1])


# --- 2. checkpoints that cannot collide -------------------------------------------------------------------------


@pytest.mark.slow
def test_mazes_whose_names_once_shared_a_checkpoint_resume_exactly(tmp_path, monkeypatch):
    for name in ("s 1", "s-1"):
        shutil.copy(ROOT / "mazes" / "open5.txt", tmp_path / f"{name}.txt")
    config = write(
        tmp_path / "two.yaml",
        f"""\
mazes: ["{tmp_path}/s 1.txt", "{tmp_path}/s-1.txt"]
episodes: 20000
max_steps: 60
eval_every: 1000
methods: {{grid-experts: {{}}}}
""",
    )
    labels = [t.label for t in make_plan(load_config(config)).tasks]
    assert checkpoint_path(tmp_path, labels[0]) != checkpoint_path(tmp_path, labels[1])
    whole = run_experiment(load_config(config), tmp_path / "whole", RunOptions(jobs=1)).run_dir
    seen = [0]

    def stop(task, kind, n):  # inside the first maze's task; the second has not started
        seen[0] += n
        if seen[0] > 8000:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(config), tmp_path / "stopped", RunOptions(jobs=1, progress=stop, pace=Pace(0.0)))
    (ckpt,) = list((e.value.run_dir / "checkpoints").glob("*.ckpt"))
    assert ckpt == checkpoint_path(e.value.run_dir, labels[0])
    at = json.loads(ckpt.read_bytes().split(b"\n")[1])["episodes"]
    # Once both names led to one file, and the second maze's task started from the first one's state.
    starts = resume_experiment(e.value.run_dir, RunOptions(jobs=1)).starts
    assert {t.label: k for t, k in starts.items()} == {labels[0]: at, labels[1]: 0} and 0 < at < 20000
    assert files(e.value.run_dir) == files(whole)


def test_a_checkpoint_copied_from_another_task_is_refused(made, stopped):
    config = load_run_config(stopped)
    labels = [t.label for t in make_plan(config).tasks]
    (mine,) = [p for p in (stopped / "checkpoints").glob("*.ckpt")]
    owner = next(label for label in labels if checkpoint_path(stopped, label) == mine)
    other = labels[-1]
    shutil.copy(mine, checkpoint_path(stopped, other))
    before = snapshot(stopped)
    refused(cli("resume", stopped), f"the checkpoint of {owner!r}, not of {other!r}")
    assert snapshot(stopped) == before


# --- 3. resume trusts no edited config or maze ------------------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("episodes: 300", "episodes: 100", "episodes (300 -> 100) changed since the run started"),
        ("eval_every: 20", "eval_every: 50", "eval_every (20 -> 50) changed"),
        ("alpha: 0.5", "alpha: 0.3", "methods.q-learning.alpha (0.5 -> 0.3) changed"),
        ("seed: 0", "seed: 4", "seed (0 -> 4) changed"),
        ("max_steps: 60", "max_steps: 61", "max_steps (60 -> 61) changed"),
        ("  q-learning:", "  q-learning@b:", "methods.q-learning (removed) changed"),
    ],
)
@pytest.mark.slow
def test_resume_refuses_an_edited_config(stopped, old, new, words):
    path = stopped / "config.yaml"
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    assert_refused_untouched(stopped, ["resume", stopped], f"{path}: ", words)


def test_resume_refuses_an_edited_maze(stopped):
    maze = stopped / "mazes" / "open5.txt"
    maze.write_text(maze.read_text().replace(".", "#", 1))
    assert_refused_untouched(stopped, ["resume", stopped], f"{maze}: changed since the run started")
    assert list((stopped / "checkpoints").glob("*.ckpt"))  # the refusal kept the checkpoint


# --- 4. every kept row accounted for ----------------------------------------------------------------------------


def _cut_finished(path: Path) -> None:
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:100]))  # the first task (finished) loses rows


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            lambda d: _cut_finished(d / "episodes.csv"),
            "q-learning/open5/seed 0 has 99 rows where the finished task wrote 300",
        ),
        (lambda d: (d / "episodes.csv").write_text(""), "episodes.csv: empty (no header line)"),
        (lambda d: (d / "episodes.csv").unlink(), "episodes.csv: missing, but it held"),
        (lambda d: (d / "evals.csv").unlink(), "evals.csv: missing, but it held"),
        (lambda d: (d / "episodes.csv").write_text("method,ma"), "episodes.csv:1: the header line is cut short"),
        (lambda d: (d / "diagnostics.csv").write_text("method,maze,seed,episode\n"), "diagnostics.csv:1: header"),
    ],
)
@pytest.mark.slow
def test_resume_refuses_rows_that_are_not_all_there(stopped, edit, words):
    edit(stopped)
    assert_refused_untouched(stopped, ["resume", stopped], words)


def test_appends_are_on_disk_before_the_checkpoint_that_counts_them(made):
    """The checkpoint's counts match the rows on disk (fsynced first): a resume keeps exactly those."""
    stopped = made[2]
    for ckpt in (stopped / "checkpoints").glob("*.ckpt"):
        header = json.loads(ckpt.read_bytes().split(b"\n")[1])
        assert header["rows"]["episodes.csv"] == header["episodes"]


# --- 5. damaged state: clear errors -----------------------------------------------------------------------------


def _ckpt(d: Path) -> Path:
    return next((d / "checkpoints").glob("*.ckpt"))


def _rewrite_header(d: Path, **changes) -> None:
    magic, header, state = _ckpt(d).read_bytes().split(b"\n", 2)
    _ckpt(d).write_bytes(magic + b"\n" + json.dumps({**json.loads(header), **changes}).encode() + b"\n" + state)


def _manifest(d: Path, change, checksum: bool = True) -> None:
    """Edit the manifest; with its checksum made to match (as someone who knew how would), so that the checks of its
    shape are reached."""
    data = change(json.loads((d / "manifest.json").read_text()))
    if checksum:
        data["checksum"] = manifest_checksum(data)
    (d / "manifest.json").write_text(json.dumps(data))


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda d: _ckpt(d).write_bytes(_ckpt(d).read_bytes()[:10]), "damaged checkpoint (not a mwurl checkpoint)"),
        (lambda d: _ckpt(d).write_bytes(_ckpt(d).read_bytes()[:-1] + b"\x00"), "its state does not match its checksum"),
        (lambda d: _rewrite_header(d, episodes=10**9), "checkpoint at episode 1000000000, outside the run's 0..299"),
        (lambda d: _rewrite_header(d, rows=[]), "damaged checkpoint (its header has the wrong shape)"),
        (lambda d: (d / "manifest.json").write_text("[]"), "damaged manifest (not a JSON object)"),
        (lambda d: (d / "manifest.json").write_text("{"), "corrupt manifest"),
        (
            lambda d: _manifest(d, lambda m: {**m, "wall_seconds": 1.0}, checksum=False),
            "its checksum does not match its contents: it was edited",
        ),
        (lambda d: _manifest(d, lambda m: {**m, "journal": []}), "'journal' must hold the journal's number of lines"),
        (lambda d: _manifest(d, lambda m: {**m, "status": "done"}), "status 'done' is not one of"),
        (lambda d: _manifest(d, lambda m: {k: v for k, v in m.items() if k != "identity"}), "'identity' must hold"),
        (
            lambda d: _manifest(d, lambda m: {k: v for k, v in m.items() if k != "format"}),
            "written by an earlier mwurl",
        ),
        (lambda d: _manifest(d, lambda m: {**m, "format": 5}), "written by a later mwurl (folder format 5"),
        (lambda d: _manifest(d, lambda m: {**m, "format": "4"}), "format '4' is not a folder format"),
        (
            lambda d: (d / "episodes.csv").write_text((d / "episodes.csv").read_text().replace(",0,", ",x,", 1)),
            "episodes.csv:2: seed 'x' is not an integer",
        ),
        (
            lambda d: (d / "episodes.csv").write_bytes(
                (d / "episodes.csv").read_bytes().replace(b"open5", b"open\xff", 1)
            ),
            "episodes.csv: not UTF-8",
        ),
    ],
)
@pytest.mark.slow
def test_damaged_state_is_one_line_and_nothing_is_rewritten(stopped, edit, words):
    edit(stopped)
    assert_refused_untouched(stopped, ["resume", stopped], words)


# --- 6. a full disk ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_full_disk_stops_the_run_with_one_line_and_resume_is_exact(made, tmp_path, monkeypatch):
    config, whole, _ = made
    calls = [0]
    real = CsvLog.append

    def full(self, text):
        calls[0] += 1
        if calls[0] == 5:  # mid-run: rows reach the files in a few batches a task
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path))
        return real(self, text)

    monkeypatch.setattr(CsvLog, "append", full)
    result = cli("run", config, "--out", tmp_path / "out", "--jobs", "1")
    line = refused(result, "cannot write (No space left on device)", "resume with: mwurl resume")
    (run_dir,) = list((tmp_path / "out").iterdir())
    assert str(run_dir) in line
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "interrupted"
    monkeypatch.setattr(CsvLog, "append", real)  # space freed
    assert cli("resume", run_dir).exit_code == 0
    assert files(run_dir) == files(whole)


@pytest.mark.slow
def test_a_full_disk_during_the_final_sort_leaves_no_partial_file(made, tmp_path, monkeypatch):
    config, whole, _ = made
    real = runner.sort_rows

    def full(*args):
        raise OSError(errno.ENOSPC, "No space left on device", "episodes.csv")

    monkeypatch.setattr(runner, "sort_rows", full)
    refused(cli("run", config, "--out", tmp_path / "out", "--jobs", "2"), "No space left on device")
    (run_dir,) = list((tmp_path / "out").iterdir())
    assert not [p for p in run_dir.rglob("*.tmp")]
    monkeypatch.setattr(runner, "sort_rows", real)
    assert cli("resume", run_dir).exit_code == 0
    assert files(run_dir) == files(whole)


# --- 7. compare on edited folders -------------------------------------------------------------------------------


def _replace_field(path: Path, line: int, column: str, value: str) -> None:
    lines = path.read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    fields = lines[line - 1].rstrip("\n").split(",")
    fields[header.index(column)] = value
    lines[line - 1] = ",".join(fields) + "\n"
    path.write_text("".join(lines))


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            lambda d: _replace_field(d / "episodes.csv", 5, "return", "nan"),
            "episodes.csv:5: column 'return' holds 'nan', not a finite number",
        ),
        (lambda d: _replace_field(d / "evals.csv", 3, "value", "inf"), "evals.csv:3: column 'value' holds 'inf'"),
        (
            lambda d: (d / "evals.csv").write_text((d / "evals.csv").read_text().replace("optimal,gap", "gap,gap", 1)),
            "evals.csv:1: column 'gap' appears twice",
        ),
        (
            lambda d: (d / "feedback.csv").write_text(
                (lambda t: t + t.splitlines(keepends=True)[-1])((d / "feedback.csv").read_text())
            ),
            "feedback.csv: reward-experts/open5/seed 1 has",
        ),
        (lambda d: (d / "diagnostics.csv").write_text(""), "diagnostics.csv: empty (no header line)"),
        (lambda d: _replace_field(d / "episodes.csv", 7, "steps", "59"), "the rows of q-learning/open5/seed 0 differ"),
    ],
)
@pytest.mark.slow
def test_compare_refuses_an_edited_folder(complete, edit, words):
    edit(complete)
    assert_refused_untouched(complete, ["compare", complete], words)


# --- 8, 9. bounded input ----------------------------------------------------------------------------------------


def _bomb() -> str:
    text, previous = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n', "a"
    for name in "bcdefgh":
        text += f"{name}: &{name} [" + ",".join([f"*{previous}"] * 9) + "]\n"
        previous = name
    return text


BASE = f"mazes: [{ROOT}/mazes/open5.txt]\nmethods: {{q-learning: {{}}}}\n"


@pytest.mark.parametrize(
    "text, words",
    [
        (_bomb() + BASE, "expands to more than 100000 values through YAML aliases"),
        (
            f"mazes: &x [{ROOT}/mazes/open5.txt, *x]\nmethods: {{q-learning: {{}}}}\n",
            "a YAML alias refers to a value that contains it",
        ),
        ("mazes: " + "[" * 3000 + "]" * 3000 + "\n", "nested too deeply"),
        ("# " + "x" * 1_000_001 + "\n" + BASE, "characters; a config holds at most 1000000"),
        (BASE + "episodes: 1e12\n", "episodes must be an integer in [1, 1e+08]"),
        (BASE + "episodes: 1e22\n", "episodes must be an integer in [1, 1e+08]"),
        (BASE + "max_steps: 1e12\n", "max_steps must be an integer in [1, 1e+07]"),
        (
            BASE + "episodes: 100000000\nmax_steps: 100000\n",
            "episodes x max_steps = 1e+13 steps per task; at most 1e+12",
        ),
        (f"mazes: [{ROOT}/mazes/maze50.txt]\nmethods: {{q-learning: {{}}}}\nmax_steps: 9000000\n", "lower max_steps"),
        (BASE + "rewards: {step: -1e308}\n", "rewards.step must be a number in [-1e+06, 1e+06]"),
        (BASE + "seeds: 1000000000\n", "seeds must be a count from 1 to 100000"),
        (BASE + "name: ../../x\n", "name '../../x' must be one folder name"),
        (BASE + "name: /tmp/elsewhere\n", "must be one folder name"),
    ],
)
@pytest.mark.slow
def test_bounded_input_through_check_and_run(tmp_path, text, words):
    config = write(tmp_path / "c.yaml", text)
    refused(cli("check", config), words)
    refused(cli("run", config, "--out", tmp_path / "out"), words)
    assert not (tmp_path / "out").exists()  # refused before anything was made


def test_a_replay_file_that_is_not_utf8_is_one_line(tmp_path):
    replay = tmp_path / "ratings.txt"
    replay.write_bytes(b"0.5\n\xff\xfe\n")
    config = write(
        tmp_path / "c.yaml",
        f"mazes: [{ROOT}/mazes/open5.txt]\nepisodes: 20\nmethods:\n"
        f"  reward-experts: {{feedback: replay, replay_file: {replay}}}\n",
    )
    line = refused(cli("check", config), f"{replay}: not UTF-8 text (byte 4)")
    assert "a replay file is a feedback.csv or one rating per line" in line


def test_a_typed_minus_sign_is_a_minus_and_a_long_answer_is_not_echoed_whole():
    assert parse_rating("\u22120.5") == -0.5 and parse_rating("\u20131") == -1.0
    with pytest.raises(ValueError) as e:
        parse_rating("9" * 100_000)
    assert len(str(e.value)) < 80 and "99980 more characters" in str(e.value)


@pytest.mark.slow
def test_leftover_temporary_files_are_noted_by_check_and_removed_by_resume(made, stopped):
    (stopped / "checkpoints" / ".x.ckpt.123.tmp").write_bytes(b"half")
    (stopped / ".episodes.csv.123.tmp").write_text("half")
    result = cli("check", stopped)
    assert result.exit_code == 1 and "left by an interrupted write" in result.output
    assert cli("resume", stopped).exit_code == 0
    assert not list(stopped.rglob("*.tmp")) and not (stopped / "checkpoints").exists()
    assert files(stopped) == files(made[1])


# --- the property: no edit ends in exit 0 with other rows -------------------------------------------------------

EDITABLE = (
    "episodes.csv",
    "evals.csv",
    "feedback.csv",
    "diagnostics.csv",
    "policies.csv",
    "config.yaml",
    "manifest.json",
)


def _edit(folder: Path, kind: str, name: str, a: float, b: float) -> None:
    path = folder / name
    if not path.exists():
        return
    data = path.read_bytes()
    lines = data.splitlines(keepends=True)
    i, j = int(a * len(lines)) % max(1, len(lines)), int(b * len(lines)) % max(1, len(lines))
    if kind == "truncate":
        path.write_bytes(data[: int(a * len(data))])
    elif kind == "delete":
        path.unlink()
    elif kind == "duplicate":
        path.write_bytes(b"".join([*lines[: i + 1], lines[i], *lines[i + 1 :]]))
    elif kind == "swap":
        lines[i], lines[j] = lines[j], lines[i]
        path.write_bytes(b"".join(lines))
    elif kind == "digit":
        digits = [k for k, c in enumerate(data) if chr(c).isdigit()]
        if digits:
            k = digits[int(a * len(digits)) % len(digits)]
            path.write_bytes(data[:k] + str((int(chr(data[k])) + 1 + int(b * 8)) % 10).encode() + data[k + 1 :])


EDITS = st.tuples(
    st.sampled_from(["truncate", "delete", "duplicate", "swap", "digit"]),
    st.sampled_from(EDITABLE),
    st.floats(0, 1),
    st.floats(0, 1),
)


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edit=EDITS)
def test_no_edit_of_a_stopped_folder_resumes_to_other_rows(made, tmp_path_factory, edit):
    folder = Path(shutil.copytree(made[2], tmp_path_factory.mktemp("edit") / "f"))
    _edit(folder, *edit)
    result = cli("resume", folder, "--jobs", "1")
    if result.exit_code != 0:
        refused(result)
    else:
        assert files(folder) == files(made[1]), edit


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edit=EDITS)
def test_no_edit_of_a_complete_folder_compares_to_other_numbers(made, tmp_path_factory, edit):
    folder = Path(shutil.copytree(made[1], tmp_path_factory.mktemp("edit") / "f"))
    reference = Path(shutil.copytree(made[1], tmp_path_factory.mktemp("ref") / "f"))
    assert cli("compare", reference, "--no-plots").exit_code == 0
    _edit(folder, *edit)
    result = cli("compare", folder, "--no-plots")
    if result.exit_code != 0:
        refused(result)
    else:
        assert (folder / "summary.csv").read_bytes() == (reference / "summary.csv").read_bytes(), edit


def test_signal_module_is_left_as_found():
    assert signal.getsignal(signal.SIGINT) is SIGINT_AT_IMPORT and signal.getsignal(signal.SIGTERM) is SIGTERM_AT_IMPORT


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(piece=st.integers(min_value=1, max_value=5000), cut=st.integers(min_value=0, max_value=10**6))
def test_the_block_scan_finds_each_tasks_rows_whatever_the_pieces_it_reads(made, monkeypatch, piece, cut):
    """A finished folder's files read in pieces of any size (the default SCAN_BYTES is every finished folder's
    check) give each task's count and hash as the manifest records them; a file cut anywhere, or one with a byte
    changed, does not pass (the line-by-line scan then names the line)."""
    from mwurl_cli.folder import rows as scanning
    from mwurl_cli.folder.manifest import read_manifest

    whole = made[1]
    manifest, config = read_manifest(whole), load_run_config(whole)
    done = finished(whole)
    order = [t.key for t in make_plan(config).tasks]
    labels = {t.key: t.label for t in make_plan(config).tasks}
    monkeypatch.setattr(scanning, "SCAN_BYTES", piece)
    for name, columns in manifest["files"].items():
        limit = {k: done[labels[k]].rows.get(name, 0) for k in order}
        digests = {k: done[labels[k]].digest(name) for k in order}
        path = whole / name
        rows = scanning.block_scan(path, columns, order, limit, digests.get, keep=set(order))
        assert rows is not None and rows.verified and rows.counts == {k: n for k, n in limit.items() if n}
        assert {k: h.hexdigest() for k, h in rows.hashes.items()} == {k: digests[k] for k in rows.counts}
        data = path.read_bytes()
        at = len(data) - 1 - cut % (len(data) - len(",".join(columns)) - 2)  # a byte of a row
        for damaged in (data[:at], data[:at] + bytes([data[at] ^ 1]) + data[at + 1 :]):
            other = Path(str(path) + ".damaged")
            other.write_bytes(damaged)
            assert scanning.block_scan(other, columns, order, limit, digests.get) is None
            other.unlink()
