"""Watching and finding runs, and handing them on: `mwurl status` (read-only, on a live, a stopped and a finished
folder), `mwurl ls`, and `mwurl report` checked in a real headless browser."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest
from commands import cli
from conftest import ROOT, THREE_METHODS, mwurl_command, write

from mwurl_cli.config.load import load_config
from mwurl_cli.run.runner import Interrupted, RunOptions, run_experiment


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file of a folder: its bytes and modification time."""
    return {
        str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.rglob("*") if p.is_file()
    }


@pytest.fixture
def stopped(tmp_path) -> Path:
    config = write(tmp_path / "short.yaml", THREE_METHODS.format(name="short"))

    def stop(task, kind, n):
        if kind == "done" and task.method == "grid-experts":
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(config), tmp_path / "out", RunOptions(jobs=1, progress=stop))
    return e.value.run_dir


def test_status_of_a_stopped_folder_says_how_to_resume_and_changes_nothing(stopped):
    before = snapshot(stopped)
    result = cli("status", stopped)
    code, out = result.exit_code, result.stdout
    assert code == 1, out
    assert f"{stopped}: interrupted" in out and "tasks 3 finished, 0 running, 3 left of 6" in out
    assert f"resume with: mwurl resume {stopped}" in out
    assert snapshot(stopped) == before


def test_status_of_a_folder_whose_writer_died_says_it_stopped(stopped):
    manifest = json.loads((stopped / "manifest.json").read_text())
    from mwurl_cli.folder.manifest import write_manifest

    write_manifest(stopped, {**manifest, "status": "running"})  # as a killed run leaves it
    record = json.loads((stopped / "progress.json").read_text())
    (stopped / "progress.json").write_text(json.dumps({**record, "status": "running", "pid": 2**22 + 7}))
    result = cli("status", stopped)
    code, out = result.exit_code, result.stdout
    assert code == 1 and f"{stopped}: stopped" in out and "its process is gone" in out, out


def test_status_of_a_damaged_or_missing_folder_is_one_line(tmp_path, stopped):
    assert cli("status", tmp_path / "nothing").exit_code == 2
    manifest = (stopped / "manifest.json").read_text()
    (stopped / "manifest.json").write_text(manifest.replace('"status": "interrupted"', '"status": "complete"'))
    done = subprocess.run([*mwurl_command(), "status", str(stopped)], capture_output=True, text=True)
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
    assert "damaged manifest (its checksum does not match its contents" in done.stderr


def status_while_stopped(process, folder: Path) -> str:
    """`mwurl status FOLDER`'s output, taken while the run writing it is stopped (SIGSTOP), so that the run cannot
    move on or end under it; the status must exit 0."""
    os.kill(process.popen.pid, signal.SIGSTOP)
    try:
        done = subprocess.run([*mwurl_command(), "status", str(folder)], capture_output=True, text=True)
    finally:
        os.kill(process.popen.pid, signal.SIGCONT)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


@pytest.mark.slow
def test_status_during_a_run_reports_progress_and_leaves_its_files_as_an_unwatched_run_s(tmp_path, spawn):
    """The all-methods config (with longer tasks, so that the run outlasts a status command on any machine): five
    status calls while it runs, each with the writer stopped (SIGSTOP) so that the run cannot end under it."""
    from mwurl_cli.config.changes import Changes, load_changed

    config, longer = ROOT / "configs" / "all-methods.yaml", ["--set", "episodes=1500"]
    loaded = load_changed(config, Changes(("episodes=1500",), ()))
    quiet = run_experiment(loaded, tmp_path / "quiet", RunOptions(jobs=2)).run_dir
    process = spawn("run", config, *longer, "--out", tmp_path / "watched", "--jobs", "2")
    process.wait_for("moment: folder made")
    (folder,) = [p for p in (tmp_path / "watched").iterdir() if not p.name.startswith(".")]
    seen = []
    for k in range(5):
        process.wait_for("moment: task done", count=1 + 7 * k)
        shown = status_while_stopped(process, folder)
        line = next(line for line in shown.splitlines() if "finished," in line)
        seen.append(int(line.split("tasks ")[1].split(" finished")[0]))
    code, _, err = process.finish()
    assert code == 0, err
    assert seen == sorted(seen) and seen[-1] > seen[0], seen  # it grew
    for name in ("episodes.csv", "evals.csv", "experts.csv", "feedback.csv", "diagnostics.csv", "policies.csv"):
        assert (folder / name).read_bytes() == (quiet / name).read_bytes(), name


@pytest.mark.slow
def test_status_says_what_a_run_does_before_its_first_task(tmp_path, spawn):
    """Before any process has its kernels ready, status says so, not only that the time left is not known."""
    process = spawn("run", ROOT / "configs" / "quickstart.yaml", "--out", tmp_path, "--jobs", "1")
    process.wait_for("moment: kernels")
    (folder,) = [p for p in tmp_path.iterdir() if not p.name.startswith(".")]
    shown = status_while_stopped(process, folder)
    assert "tasks 0 finished, 0 running, 30 left" in shown, shown
    assert "starting the workers and compiling or loading the kernels" in shown, shown
    code, _, err = process.finish()
    assert code == 0, err


def test_ls_lists_every_folder_with_its_status_and_overrides(tmp_path, stopped):
    config = write(tmp_path / "small.yaml", THREE_METHODS.format(name="small"))
    assert cli("run", config, "--out", tmp_path / "out", "--set", "episodes=40").exit_code == 0
    assert cli("run", config, "--out", tmp_path / "out", "--seeds", "1", "--episodes", "30").exit_code == 0
    result = cli("ls", tmp_path / "out", "--format", "json")
    code, out = result.exit_code, result.stdout
    assert code == 0
    rows = {r["name"]: r for r in json.loads(out)}
    assert len(rows) == 3
    assert rows[stopped.name]["status"] == "interrupted" and rows[stopped.name]["overrides"] == ""
    made = sorted(r["overrides"] for n, r in rows.items() if n != stopped.name)
    assert made == ["--seeds 1 --episodes 30", "--set episodes=40"], made
    assert {r["config"] for r in rows.values()} == {"short", "small"}
    result = cli("ls", tmp_path / "out", "--status", "interrupted", "--format", "csv")
    code, out = result.exit_code, result.stdout
    assert out.splitlines()[0].startswith("name,status,started") and len(out.splitlines()) == 2


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _browser(html: Path, shot: Path) -> str:
    """The page as headless Chromium renders it (a screenshot into `shot`), and its DOM after load."""
    chromium = CHROMIUM
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        f"--user-data-dir={html.parent / 'chromium-profile'}",
    ]
    env = {**os.environ, "HOME": str(html.parent)}
    subprocess.run(
        [chromium, *flags, "--window-size=1000,2600", f"--screenshot={shot}", html.as_uri()],
        check=True,
        capture_output=True,
        env=env,
        timeout=120,
    )
    dom = subprocess.run(
        [chromium, *flags, "--virtual-time-budget=10000", "--dump-dom", html.as_uri()],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    ).stdout
    return dom


@pytest.mark.skipif(
    CHROMIUM is None, reason="needs Chromium: apt-get install chromium (the README's test command does)"
)
@pytest.mark.slow
@pytest.mark.parametrize("config", ["quickstart.yaml", "study-eta.yaml"])
def test_the_report_is_one_page_that_a_browser_draws_whole(tmp_path, config):
    text = (ROOT / "configs" / config).read_text().replace("episodes: 300", "episodes: 60")
    text = text.replace("seeds: 5", "seeds: 2")  # and test_seeds: the page, not the numbers, is what is tested
    source = write(tmp_path / config, text.replace("mazes/", f"{ROOT}/mazes/"))
    run_dir = run_experiment(
        load_config(source) if "study" not in config else _study(source), tmp_path / "out", RunOptions(jobs=2)
    ).run_dir
    before = snapshot(run_dir)
    result = cli("report", run_dir, "--out", tmp_path / "report.html")
    code, out = result.exit_code, result.stdout
    assert code == 0 and "report: " in out, out
    assert snapshot(run_dir) == before  # the report changed nothing in the folder
    dom = _browser(tmp_path / "report.html", tmp_path / "report.png")
    assert (tmp_path / "report.png").stat().st_size > 10_000
    images = dom.split('data-images="')[1].split('"')[0]
    loaded, _, total = images.partition(" of ")
    assert loaded == total and int(total) >= 6, images  # every figure drew
    for words in ("Summary", "final return", "Provenance", "config sha256", "numba", "Methods", run_dir.name):
        assert words in dom, words
    assert "http://" not in dom.replace("http://www.w3.org", "") and "https://" not in dom  # nothing from outside


def _study(path: Path):
    from mwurl_cli.config.sweep import load_study

    return load_study(path)
