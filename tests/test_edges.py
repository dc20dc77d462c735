"""The last edges, each through the command line as a user meets it: a cluster that is not there (a missing
scheduler file, a refused address, local:0, a file naming a dead port, a signal while waiting for one), a full disk
while the folder is made, numbers too large for a float, a plan too large to hold, a refused comparison, a lock file
that is a folder, a folder moved while its run writes, Gymnasium keywords of the wrong type. Each is one line and
exit 2 (or 130/143 for a signal), leaves nothing behind, and `check` of what is left says what `resume` will do."""

from __future__ import annotations

import errno
import json
import shutil
import signal
import socket
import threading
from pathlib import Path

import pytest
from commands import cli, command, names, one_error
from conftest import ROOT, needs, write

#: Four rooms with two methods: long enough (thousands of episodes) that a test can act while it runs.
PROBE = f"""\
name: probe
mazes: [{ROOT}/mazes/four-rooms.txt]
rewards: {{step: -1, goal: 0}}
episodes: 400
max_steps: 150
seeds: 2
eval_every: 20
methods:
  q-learning: {{alpha: 0.5}}
  policy-experts: {{update: exp, signal: q-star}}
"""


@pytest.fixture
def probe(tmp_path) -> Path:
    return write(tmp_path / "probe.yaml", PROBE)


DASK = needs("distributed", "dask")
CLUSTERS = [
    pytest.param(
        "no-such-dir/scheduler.json", ["no such scheduler file", "dask scheduler --scheduler-file"], marks=DASK
    ),
    pytest.param("local:0", ["local:N needs a number of workers N >= 1"], marks=DASK),
    pytest.param("tcp://127.0.0.1:1", ["no scheduler answers there"], marks=[DASK, pytest.mark.slow]),  # Dask's 5 s
    pytest.param("dead.json", ["no scheduler answers there"], marks=[DASK, pytest.mark.slow]),
]


@pytest.mark.parametrize("address, words", CLUSTERS)
def test_a_cluster_that_is_not_there_is_one_line_and_no_folder(probe, tmp_path, address, words, monkeypatch):
    write(tmp_path / "dead.json", json.dumps({"address": "tcp://127.0.0.1:1", "type": "Scheduler"}))
    monkeypatch.chdir(tmp_path)
    result = cli("run", probe, "--cluster", address, "--out", tmp_path / "out")
    code, err = result.exit_code, result.stderr
    one_error(code, err, f"--cluster {address}", *words)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_missing_scheduler_file_through_the_installed_command(probe, tmp_path):
    code, _, err = command("run", probe, "--cluster", "no-such-dir/scheduler.json", "--out", tmp_path / "out")
    one_error(code, err, "no such scheduler file")
    assert not (tmp_path / "out").exists()


@pytest.fixture
def silent():
    """A local port that takes connections and never says a word: Dask's client waits for its handshake there until
    its timeout (an outside address may be answered by a proxy on some networks)."""
    with socket.create_server(("127.0.0.1", 0)) as server:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"


@pytest.fixture
def talker():
    """A local server that answers every connection with bytes that are not Dask's (an HTTP server's, say)."""
    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def answer() -> None:
        server.settimeout(0.1)
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            with conn:
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 8)

    thread = threading.Thread(target=answer, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join()
    server.close()


@pytest.mark.slow
def test_a_server_that_is_not_dask_is_one_line_and_no_folder(probe, tmp_path, talker):
    code, _, err = command("run", probe, "--cluster", talker, "--out", tmp_path / "out")
    one_error(code, err, f"--cluster {talker}", "something answers there, but not a Dask scheduler")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_the_first_signal_while_waiting_for_a_cluster_stops_at_once(probe, tmp_path, spawn, silent, signum):
    """An address that never answers: the wait has a deadline, and a first signal acts in it."""
    process = spawn("run", probe, "--cluster", silent, "--out", tmp_path / "out")
    process.wait_for("moment: waiting for the cluster")
    process.signal(signum)
    code, _, err = process.finish()
    assert code == 128 + signum and err.strip() == "interrupted before the run started; nothing was written", err
    assert not (tmp_path / "out").exists()


def test_a_full_disk_while_the_folder_is_made_leaves_nothing(probe, tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from mwurl_cli.cli import app
    from mwurl_cli.folder import manifest

    real = manifest.write_atomic

    def full(path, data):
        if path.name == "manifest.json":
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, data)

    monkeypatch.setattr(manifest, "write_atomic", full)
    result = CliRunner().invoke(app, ["run", str(probe), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "cannot create the results folder (No space left on device); nothing was kept" in result.output
    assert list((tmp_path / "out").iterdir()) == []  # no .partial folder left


def test_no_room_for_the_first_files_is_refused_before_anything_is_made(probe, tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from mwurl_cli.cli import app

    monkeypatch.setattr(shutil, "disk_usage", lambda path: shutil._ntuple_diskusage(10**9, 10**9 - 4096, 4096))
    result = CliRunner().invoke(app, ["run", str(probe), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "4096 bytes free on its disk" in result.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["1e400", "-1e400", str(10**400)])
@pytest.mark.parametrize(
    "key", ["methods.q-learning.epsilon", "rewards.step", "gamma", "dynamics.slip", "episodes", "seed"]
)
def test_numbers_too_large_for_a_float_are_one_line_naming_the_key(tmp_path, key, value):
    result = cli("check", ROOT / "configs" / "quickstart.yaml", "--set", f"{key}={value}")
    code, err = result.exit_code, result.stderr
    assert names(one_error(code, err), key, "too large for a number")


def test_a_number_too_large_in_a_config_file_names_its_line(tmp_path):
    text = (ROOT / "configs" / "quickstart.yaml").read_text().replace("episodes: 300", "episodes: 1e400")
    code, _, err = command("check", write(tmp_path / "big.yaml", text))
    assert names(one_error(code, err), "big.yaml:", "episodes must be an integer", "too large for a number")


@pytest.mark.slow
def test_a_plan_too_large_to_hold_is_refused_with_its_count_and_the_bound(tmp_path):
    code, _, err = command("check", ROOT / "configs" / "all-methods.yaml", "--set", "seeds=100000")
    assert names(one_error(code, err), "2 maze(s) x 7 method(s) x 100000 seed(s) = 1400000 tasks", "at most 100000")
    aliases = ["  q-learning: &p {alpha: 0.5}", *(f"  q-learning@v{i}: *p" for i in range(3000))]
    many = write(tmp_path / "many.yaml", f"mazes: [{ROOT}/mazes/open5.txt]\nmethods:\n" + "\n".join(aliases) + "\n")
    code, _, err = command("check", many, "--set", "seeds=100000")
    assert names(one_error(code, err), "3001 method(s) x 100000 seed(s) = 300100000 tasks", "at most 100000")
    sweep = (ROOT / "configs" / "study-eta.yaml").read_text()
    code, _, err = command("check", write(tmp_path / "sweep.yaml", sweep), "--set", "seeds=3000")
    assert names(one_error(code, err), "more than 100000 tasks in its first", "a run holds at most that")


@pytest.mark.slow
def test_a_refused_comparison_makes_no_folder(tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    code, _, err = command("compare", bad, bad, "--out", tmp_path / "cmp")
    one_error(code, err, "not a results folder")
    assert not (tmp_path / "cmp").exists()


@pytest.fixture
def stopped(probe, tmp_path) -> Path:
    """A probe run stopped after its first task: resumable."""
    from mwurl_cli.config.load import load_config
    from mwurl_cli.run.runner import Interrupted, RunOptions, run_experiment

    def stop(task, kind, n):
        if kind == "done":
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as e:
        run_experiment(load_config(probe), tmp_path / "out", RunOptions(jobs=1, progress=stop))
    return e.value.run_dir


@pytest.mark.slow
def test_a_lock_file_that_is_a_folder_is_refused_alike_by_check_and_resume(stopped):
    (stopped / ".owner.lock").mkdir()
    for verb in ("check", "resume"):
        code, _, err = command(verb, stopped)
        one_error(code, err, ".owner.lock: a directory, not mwurl's lock file; remove it")
    (stopped / ".owner.lock").rmdir()
    code, out, _ = command("check", stopped)
    assert code == 1 and "resume with" in out


@pytest.mark.slow
def test_a_folder_in_use_is_refused_alike_by_check_and_resume(stopped):
    from mwurl_cli.folder.lock import FolderLock

    with FolderLock(stopped, "mwurl run probe.yaml (held by the test)"):
        for verb in ("check", "resume", "compare"):
            code, _, err = command(verb, stopped)
            one_error(code, err, "in use by another mwurl", "held by the test")


@pytest.mark.slow
def test_a_folder_moved_while_its_run_writes_is_followed_where_it_went(tmp_path, spawn):
    config = write(tmp_path / "long.yaml", PROBE.replace("episodes: 400", "episodes: 20000"))
    process = spawn("run", config, "--out", tmp_path / "out", "--jobs", "1")
    process.wait_for("moment: task")
    (folder,) = list((tmp_path / "out").iterdir())
    moved = tmp_path / "elsewhere"
    folder.rename(moved)
    code, _, err = process.finish()
    line = one_error(code, err, f"the results folder was moved to {moved}", f"resume with: mwurl resume {moved}")
    assert str(folder) in line
    assert json.loads((moved / "manifest.json").read_text())["status"] == "interrupted"
    code, out, _ = command("check", moved)
    assert code == 1 and f"mwurl resume {moved}" in out


@needs("gymnasium", "gym")
@pytest.mark.parametrize(
    "entry, words",
    [
        ("gym:FrozenLake-v1?is_slippery=maybe", ["is_slippery=maybe is not of type bool"]),
        ("gym:FrozenLake-v1?render_mode=human", ["render_mode is for watching an environment"]),
        ("gym:FrozenLake-v1?slippery=true", ["takes no keyword 'slippery'", "is_slippery"]),
        ("gym:Taxi-v4?is_rainy=1", ["is_rainy=1 is not of type bool"]),
    ],
)
def test_gymnasium_keywords_are_checked_against_the_environment(tmp_path, entry, words):
    config = write(tmp_path / "g.yaml", f"mazes: ['{entry}']\nmethods:\n  q-learning: {{}}\n")
    result = cli("check", config)
    code, err = result.exit_code, result.stderr
    assert names(one_error(code, err), *words)


@pytest.mark.slow
def test_a_signal_during_a_sweeps_final_summary_says_what_is_kept(tmp_path, spawn):
    sweep = (ROOT / "configs" / "study-eta.yaml").read_text().replace("episodes: 300", "episodes: 20")
    config = write(
        tmp_path / "s.yaml",
        sweep.replace("mazes: [mazes/open5.txt, mazes/tiny.txt]", f"mazes: [{ROOT}/mazes/tiny.txt]"),
    )
    process = spawn("run", config, "--out", tmp_path / "out", env={"MWURL_TEST_HOLD": "summary"})  # held there
    process.wait_for("moment: summary")
    process.signal(signal.SIGTERM)
    code, _, err = process.finish()
    said = [line for line in err.splitlines() if line.strip() and not line.startswith("[")]
    assert code == 143 and len(said) == 1 and said[0].startswith("interrupted after the run: its rows are complete")
    (folder,) = list((tmp_path / "out").iterdir())
    assert command("check", folder)[0] == 0
