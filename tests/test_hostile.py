"""The hostile round on the readers and writers beside a run (report, export, plot, compare, status, ls), each case
through the command line with its reproduction: no output path can harm a folder, no name reaches a terminal as an
escape sequence, every compiled call returns in time for a signal, a damaged record or manifest is one line, a full
disk or a bad --out is one line with nothing left behind, and status never contradicts check."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from commands import cli, command, names, one_error, refused
from conftest import ROOT, needs, write

from mwurl_cli.folder.manifest import write_manifest

SMALL = f"""\
name: small
mazes: [{ROOT}/mazes/open5.txt]
rewards: {{step: -1, goal: 0}}
episodes: 30
max_steps: 50
seeds: 2
eval_every: 10
methods:
  q-learning: {{alpha: 0.5}}
  policy-experts: {{update: exp, signal: q-star}}
"""


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("hostile")
    config = write(base / "small.yaml", SMALL)
    result = cli("run", config, "--out", base / "out", "--jobs", "1", "--quiet")
    code, out = result.exit_code, result.output
    assert code == 0, out
    (folder,) = (base / "out").iterdir()
    return folder


@pytest.fixture
def folder(made, tmp_path) -> Path:
    return Path(shutil.copytree(made, tmp_path / "folder"))


def _edit_manifest(folder: Path, change) -> None:
    manifest = json.loads((folder / "manifest.json").read_text())
    write_manifest(folder, change(manifest) or manifest)  # with its checksum made anew: only the shape protects


# --- 1. no output path harms a folder ---------------------------------------------------------------------------


@pytest.mark.parametrize("target", ["manifest.json", "episodes.csv", "evals.csv", "config.yaml", "mazes/open5.txt"])
def test_report_never_writes_over_a_file_the_folder_checks(folder, target):
    before = snapshot(folder)
    refused(cli("report", folder, "--out", folder / target), "which the results folder checks", "nothing")
    assert snapshot(folder) == before
    assert cli("check", folder).exit_code == 0


def test_a_link_that_points_into_the_folder_is_refused_like_its_target(folder, tmp_path):
    link = tmp_path / "report.html"
    link.symlink_to(folder / "evals.csv")
    before = snapshot(folder)
    refused(cli("report", folder, "--out", link), f"would replace {folder / 'evals.csv'}")
    assert snapshot(folder) == before and link.is_symlink()


@needs("polars", "parquet")
@pytest.mark.parametrize("target", ["manifest.json", "mazes", "."])
def test_export_never_writes_into_or_over_what_the_folder_checks(folder, target):
    before = snapshot(folder)
    refused(cli("export", folder, "--out", folder / target), "write the parquet export elsewhere")
    assert snapshot(folder) == before


@needs("polars", "parquet")
def test_export_to_a_file_is_one_line(folder, tmp_path):
    assert names(refused(cli("export", folder, "--out", write(tmp_path / "a-file", "x"))), "is a file, not a folder")


def test_a_report_beside_the_rows_is_written_whole(folder):
    result = cli("report", folder)
    code, out = result.exit_code, result.output
    assert code == 0 and (folder / "report.html").stat().st_size > 10_000, out
    assert not [p for p in folder.iterdir() if p.name.endswith(".tmp")]
    assert cli("check", folder).exit_code == 0


# --- 6. bad --out: a folder, a FIFO, a device, /proc, a full disk ---------------------------------------------------


def test_a_report_to_a_folder_a_fifo_a_device_or_proc_is_one_line(folder, tmp_path):
    fifo = tmp_path / "fifo.html"
    os.mkfifo(fifo)
    for target, words in (
        (tmp_path, "is a folder; give the report a file name"),
        (fifo, "is a FIFO, not a file"),
        (Path("/dev/full"), "is a device, not a file"),
        (Path("/proc/mwurl-report.html"), "cannot write the report"),
    ):
        refused(cli("report", folder, "--out", target), str(target), *words.split(";")[:1])
    assert not (folder / "report.html").exists()


def _unshare_works() -> bool:
    done = subprocess.run(["unshare", "-rm", "true"], capture_output=True)
    return done.returncode == 0


TMPFS = pytest.mark.skipif(not _unshare_works(), reason="needs unshare -rm (user namespaces) for a small tmpfs")


def in_small_disk(tmp_path: Path, size: str, script: str) -> subprocess.CompletedProcess:
    """`script` (sh) run with DISK a tmpfs of `size` of its own: a real full disk, in a user namespace."""
    disk = tmp_path / "disk"
    disk.mkdir()
    wrapped = f"mount -t tmpfs -o size={size} tmpfs {disk} && DISK={disk} && {script}"
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    return subprocess.run(["unshare", "-rm", "sh", "-c", wrapped], capture_output=True, text=True, env=env, timeout=600)


@TMPFS
@pytest.mark.slow
def test_report_plot_and_export_on_a_full_disk_are_one_line_and_leave_no_partial_file(made, tmp_path):
    err = tmp_path / "err"
    script = f"""
        cp -r {made} $DISK/f && (cat /dev/zero > $DISK/fill 2>/dev/null; true)
        for args in "report $DISK/f" "plot $DISK/f" "export $DISK/f"; do
          mwurl $args >/dev/null 2>{err}; echo "exit $? $(cat {err} | tr '\\n' '|')"
        done
        ls -a $DISK/f $DISK/f/plots $DISK/f/parquet 2>/dev/null | tr '\\n' ' '; echo
        mwurl check $DISK/f >/dev/null; echo "check $?"
    """
    done = in_small_disk(tmp_path, "4m", script)
    lines = done.stdout.splitlines()
    assert len(lines) == 5, done.stdout + done.stderr
    for line in lines[:3]:
        assert line.startswith("exit 2 error: ") and line.count("|") == 1, line
        assert "No space left on device" in line or "no space left on its disk" in line, line
        assert "nothing was" in line and "Traceback" not in line, line
    assert ".tmp" not in lines[3] and "report.html" not in lines[3], lines[3]
    assert lines[4] == "check 0"


@TMPFS
@pytest.mark.slow
def test_a_full_disk_mid_run_leaves_the_manifest_interrupted_and_resume_is_exact(tmp_path):
    config = write(
        tmp_path / "fill.yaml", SMALL.replace("episodes: 30", "episodes: 30000").replace("seeds: 2", "seeds: 4")
    )
    err = tmp_path / "err"
    script = f"""
        mwurl run {config} --out $DISK --jobs 1 --quiet >/dev/null 2>{err}; echo "exit $?"
        d=$(ls -d $DISK/small-*); python -c "import json; print(json.load(open('$d/manifest.json'))['status'])"
        mwurl status $d >/dev/null; echo "status $?"; mwurl check $d >/dev/null; echo "check $?"
        grep -v '^\\[' {err}
    """
    done = in_small_disk(tmp_path, "3m", script)
    lines = done.stdout.splitlines()
    assert lines[:4] == ["exit 2", "interrupted", "status 1", "check 1"], done.stdout + done.stderr
    assert "No space left on device" in lines[4] and "resume with: mwurl resume" in lines[4]


# --- 2. names reach a terminal as text ---------------------------------------------------------------------------

EVIL = "esc\x1b]0;HACKED\x07\x1b[31mRED\x1b[2J[bold]B\u202e"


def test_a_config_name_with_control_characters_is_refused(tmp_path):
    config = write(tmp_path / "e.yaml", SMALL.replace("name: small", 'name: "esc\\e]0;HACKED\\a"'))
    assert names(refused(cli("check", config)), "name holds the control character \\x1b")


def test_names_from_a_folder_reach_ls_status_and_the_report_as_text(folder, tmp_path):
    def evil(m):
        m["identity"]["config"]["name"] = EVIL
        m["command"] = f"mwurl run {EVIL}"

    _edit_manifest(folder, evil)
    _, listed, _ = command("ls", folder.parent, env={**os.environ, "COLUMNS": "300"})
    code, shown, _ = command("status", folder)
    for out in (listed, shown):
        assert "\x1b" not in out and "\x07" not in out and "\u202e" not in out, out
    assert "esc\\x1b]0;HACKED\\x07" in listed and "[bold]" in shown and "\\u202e" in shown


# --- 3. every compiled call returns in time for a signal -----------------------------------------------------------


@pytest.mark.slow
def test_a_signal_during_a_long_exact_evaluation_stops_the_run(tmp_path, spawn):
    """300 x 300 open cells at max_steps 100,000: each exact evaluation is 9e9 state-steps (minutes in one compiled
    call). The warm-up's first evaluation runs in pieces, and SIGINT stops it; the second signal is not needed."""
    rows = ["." * 300] * 300
    write(tmp_path / "open300.txt", "\n".join(["S" + "." * 299, *rows[1:-1], "." * 299 + "G"]) + "\n")
    text = f"name: big\nmazes: [{tmp_path / 'open300.txt'}]\nepisodes: 2\nmax_steps: 100000\n"
    config = write(tmp_path / "big.yaml", text + "methods:\n  q-learning: {}\n")
    process = spawn("run", config, "--out", tmp_path / "out", env={"MWURL_TEST_HOLD": "kernels"})
    process.wait_for("moment: kernels")
    process.signal(signal.SIGINT)  # released from the hold: the warm-up (one episode, then an evaluation) runs
    process.wait_for("moment: signal 2")
    code, _, err = process.finish()
    assert code == 130 and "interrupted: finished rows are kept in" in err, err


# --- 4. status --watch ends, and a signal ends it with one line ---------------------------------------------------


def _record(folder: Path, **fields) -> None:
    record = {"format": 1, "pid": os.getpid(), "host": socket.gethostname(), "updated": time.time(), **fields}
    (folder / "progress.json").write_text(json.dumps(record))


@pytest.mark.parametrize(
    "fields, state",
    [
        ({"host": "another-machine", "updated": time.time() - 1490}, "stale"),
        ({"pid": 0}, "stopped"),
        ({"pid": -1}, "stopped"),
        ({"pid": 10**30}, "stopped"),
    ],
)
def test_watch_ends_on_a_record_of_another_host_or_no_process(folder, fields, state):
    _edit_manifest(folder, lambda m: m.update(status="running"))
    _record(folder, status="running", **fields)
    code, out, err = command("status", folder, "--watch", timeout=60)
    assert code == 1 and f"{folder}: {state}" in out and "resume with" in out and not err, out + err


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_watch_with_one_line(folder, spawn, signum):
    _edit_manifest(folder, lambda m: m.update(status="running"))
    _record(folder, status="running", host="another-machine")  # fresh: watched until a signal
    process = spawn("status", folder, "--watch")
    process.wait_for("moment: started")
    process.signal(signum)
    code, _, err = process.finish()
    assert code == 128 + signum and err == f"stopped watching {folder}; the run goes on as it was\n", err


# --- 5. damaged records and manifests ----------------------------------------------------------------------------

DAMAGED_RECORDS = [
    '{"format": 1, "pid": 100000000000000000000000000000, "host": "' + socket.gethostname() + '"}',
    "[" * 100_000 + "]" * 100_000,
    '{"format": 1, "stages": {"run": {"total": "many"}}}',
    '{"format": 1, "episodes": [1, 2]}',
    '{"format": 1, "best": [{"maze": 1}]}',
    '{"format": 1, "eta": "soon", "elapsed": null}',
    " " * (5 << 20),
]


@pytest.mark.parametrize("text", DAMAGED_RECORDS, ids=range(len(DAMAGED_RECORDS)))
def test_a_damaged_progress_record_is_a_note_and_ls_goes_on(folder, text):
    _edit_manifest(folder, lambda m: m.update(status="running"))
    (folder / "progress.json").write_text(text)
    result = cli("status", folder)
    code, out = result.exit_code, result.output
    assert code == 1 and f"{folder}: stopped" in out and "Traceback" not in out, out
    assert "the progress record" in out or "its process is gone" in out, out  # a pid of no process: gone
    result = cli("ls", folder.parent)
    code, out = result.exit_code, result.output
    assert code == 0 and "folder" in out and "stopped" in out, out


@pytest.mark.parametrize(
    "text, words",
    [("[" * 100_000 + "]" * 100_000, "nested too deeply"), ('{"format": 3', "corrupt manifest")],
)
def test_a_damaged_manifest_is_one_line_for_every_reader_and_ls_shows_it(folder, text, words):
    (folder / "manifest.json").write_text(text)
    for verb in ("status", "check", "report", "compare", "resume"):
        refused(cli(verb, folder), "manifest.json", words)
    result = cli("ls", folder.parent)
    code, out = result.exit_code, result.output
    assert code == 0 and "damaged" in out, out


def test_a_manifest_of_wrong_types_is_one_line_or_shown_as_it_reads(folder):
    _edit_manifest(folder, lambda m: m.update(command=["not", "text"], started=7, wall_seconds="long"))
    result = cli("status", folder)
    code, out = result.exit_code, result.output
    assert code == 0 and "command: -" in out and "Traceback" not in out, out
    _edit_manifest(folder, lambda m: m.update(journal={"lines": "many", "link": "", "rows": 0}))
    refused(cli("status", folder), "'journal' must hold")


# --- 7. path components longer than a file name may be ----------------------------------------------------------


def test_a_name_longer_than_the_system_allows_is_one_line(folder, tmp_path):
    long = tmp_path / ("x" * 300)
    for args in (
        ("check", long),
        ("show", long),
        ("status", long),
        ("report", folder, "--out", long),
        ("ls", long),
        ("check", write(tmp_path / "m.yaml", SMALL.replace(f"{ROOT}/mazes/open5.txt", str(long)))),
    ):
        assert refused(cli(*args)).startswith("error: ")
    result = cli("run", tmp_path / "m.yaml", "--maze", f"{long}.txt", "--out", tmp_path / "out")
    code, out = result.exit_code, result.output
    assert one_error(code, out).startswith("error: ")


def test_a_maze_name_too_long_for_its_figures_is_refused(tmp_path):
    maze = write(tmp_path / (("m" * 245) + ".txt"), (ROOT / "mazes" / "open5.txt").read_text())
    assert names(
        refused(cli("check", write(tmp_path / "m.yaml", SMALL.replace(f"{ROOT}/mazes/open5.txt", str(maze))))),
        "at most 100",
    )


# --- 8. a valid eta never writes NaN -----------------------------------------------------------------------------


@pytest.mark.parametrize("eta, gamma", [("1e300", "0.99999999999"), ("1e308", "0.9")])
def test_an_eta_that_would_overflow_mirror_descent_is_refused(tmp_path, eta, gamma):
    config = write(tmp_path / "md.yaml", SMALL.replace("  policy-experts: {update: exp, signal: q-star}\n", ""))
    args = ["--method", "mirror-descent", "--set", f"methods.mirror-descent.eta={eta}", "--set", f"gamma={gamma}"]
    refused(cli("run", config, *args, "--out", tmp_path / "out"), "methods.mirror-descent.eta", "overflow")
    assert not (tmp_path / "out").exists()


def test_mirror_descent_at_gamma_one_names_gamma(tmp_path):
    config = write(tmp_path / "md.yaml", SMALL.replace("  policy-experts: {update: exp, signal: q-star}\n", ""))
    for args in (["--method", "mirror-descent"], ["--set", "methods.mirror-descent.eta=1"]):
        line = refused(cli("run", config, *args, "--out", tmp_path / "out"), "gamma: is 1", "needs gamma < 1")
        assert "open5" not in line


# --- 9. status never contradicts check, and a stopped folder runs nothing -----------------------------------------


def test_an_edited_csv_makes_status_refuse_as_check_does(folder):
    path = folder / "evals.csv"
    path.write_text(path.read_text().replace(",", ";", 3))  # same size: found by check alone
    assert cli("check", folder).exit_code == 2
    result = cli("status", folder)
    code, out = result.exit_code, result.output
    assert code == 0 and "its rows were not read: mwurl check" in out, out
    path.write_text(path.read_text() + "x\n")  # a different size: status refuses too
    refused(cli("status", folder), "evals.csv", "where the run left", "mwurl check")


def test_a_lock_file_that_is_a_folder_makes_status_refuse_as_resume_does(folder):
    (folder / ".owner.lock").mkdir()
    for verb in ("status", "resume", "check"):
        assert names(refused(cli(verb, folder)), ".owner.lock: a directory")


@pytest.mark.slow
def test_a_stopped_run_shows_no_running_task(tmp_path, spawn):
    config = write(tmp_path / "s.yaml", SMALL.replace("episodes: 30", "episodes: 2000").replace("seeds: 2", "seeds: 4"))
    held = {"MWURL_TEST_HOLD": "task done"}  # the writer holds at its first task until the signal: more to come
    process = spawn("run", config, "--out", tmp_path / "out", "--jobs", "2", env=held)
    process.wait_for("moment: task done")
    process.signal(signal.SIGINT)
    assert process.finish()[0] == 130
    (run_dir,) = (tmp_path / "out").iterdir()
    result = cli("status", run_dir)
    code, out = result.exit_code, result.output
    assert code == 1 and ", 0 running," in out, out


# --- 10. the smaller ones -------------------------------------------------------------------------------------------


def test_an_empty_cluster_address_is_refused(tmp_path):
    config = write(tmp_path / "s.yaml", SMALL)
    refused(cli("run", config, "--cluster", "", "--out", tmp_path / "out"), "--cluster ''", "give an address")
    assert not (tmp_path / "out").exists()


def test_no_plots_with_a_format_is_refused(folder):
    assert names(refused(cli("compare", folder, "--no-plots", "--format", "svg")), "--format", "--no-plots")


@pytest.mark.parametrize(
    "line, words",
    [
        ('gamma: "1.0"', "in quotes: write the number without them"),
        ("dynamics: {stochastic_wind: yes, wind: [0, 0, 0, 0, 0]}", "must be true or false; got 'yes'"),
    ],
)
def test_text_is_not_taken_for_a_number_or_a_boolean(tmp_path, line, words):
    assert names(refused(cli("check", write(tmp_path / "c.yaml", SMALL + line + "\n"))), words)


@pytest.mark.slow
def test_a_signal_after_the_work_is_done_still_gives_its_exit_code(tmp_path, spawn):
    config = write(tmp_path / "s.yaml", SMALL)
    process = spawn("check", config, env={"MWURL_TEST_HOLD": "ended"})
    process.wait_for("moment: ended")
    process.signal(signal.SIGTERM)
    code, out, _ = process.finish()
    assert code == 143 and out.startswith("ok: "), out


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["drawing", "figure"])
def test_an_interrupted_plot_says_what_it_left(folder, spawn, moment):
    """Before the figures, and while the drawing processes are at them (the first one back, the others being
    drawn): one line, exit 130, no temporary file, the folder sound."""
    process = spawn("plot", folder, env={"MWURL_TEST_HOLD": moment})
    process.wait_for(f"moment: {moment}")
    process.signal(signal.SIGINT)
    code, _, err = process.finish()
    assert code == 130 and "no row was changed" in err and "each one there is whole" in err, err
    assert not [p for p in folder.rglob("*") if p.name.endswith(".tmp")]
    assert cli("check", folder).exit_code == 0


def test_an_oserror_of_the_machine_is_one_line(monkeypatch, folder):
    from mwurl_cli.face import status

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(folder / "x"))

    monkeypatch.setattr(status, "status_of", full)
    assert names(refused(cli("status", folder)), "no space left on its disk")
