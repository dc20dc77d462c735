"""tasks.journal: one chained line per finished task. Every way a line can be damaged is one located line from
`mwurl check` (exit 2); a line a kill cut short, or lines past the manifest's last count, are what an interrupted
run leaves, and a resume goes on from them exactly; a folder of the format before the journal still opens."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from commands import cli, names, refused
from conftest import ROOT, write
from folders import finished, rewrite_journal

from mwurl_cli.folder.journal import JOURNAL, link
from mwurl_cli.folder.manifest import read_manifest, write_manifest

CONFIG = f"""\
name: four
mazes: [{ROOT / "mazes" / "open5.txt"}, {ROOT / "mazes" / "tiny.txt"}]
rewards: {{step: -1, goal: 0}}
episodes: 30
max_steps: 50
seeds: 2
eval_every: 10
methods:
  q-learning: {{alpha: 0.5}}
"""
COMPARED = ("episodes.csv", "evals.csv")


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> Path:
    """A complete folder of four tasks."""
    base = tmp_path_factory.mktemp("journal")
    config = write(base / "four.yaml", CONFIG)
    assert cli("run", config, "--out", base / "out", "--jobs", "1", "--quiet").exit_code == 0
    (folder,) = list((base / "out").iterdir())
    return folder


@pytest.fixture
def folder(made, tmp_path) -> Path:
    copy = tmp_path / "folder"
    shutil.copytree(made, copy)
    return copy


def lines(folder: Path) -> list[str]:
    return (folder / JOURNAL).read_text().splitlines(keepends=True)


def test_each_finished_task_is_one_line_vouched_for_by_the_one_before(made):
    manifest = read_manifest(made)
    text, previous = lines(made), manifest["identity"]["config_sha256"][:32]
    assert len(text) == 4 == manifest["journal"]["lines"] and "tasks" not in manifest and manifest["format"] == 4
    for line in text:
        line_link, _, body = line.rstrip("\n").partition(" ")
        assert link(previous, body) == line_link
        previous = line_link
    assert manifest["journal"]["link"] == previous
    assert set(finished(made)) == {f"q-learning/{m}/seed {s}" for m in ("open5", "tiny") for s in (0, 1)}
    assert manifest["journal"]["rows"] == sum(sum(e.rows.values()) for e in finished(made).values())


def _edit(folder: Path) -> None:
    text = lines(folder)
    text[1] = text[1].replace('"seconds":', '"seconds":1', 1)
    (folder / JOURNAL).write_text("".join(text))


def _swap(folder: Path) -> None:
    text = lines(folder)
    (folder / JOURNAL).write_text("".join([text[1], text[0], *text[2:]]))


def _duplicate(folder: Path) -> None:
    text = lines(folder)
    (folder / JOURNAL).write_text("".join([*text[:3], text[2], text[3]]))


def _drop(folder: Path) -> None:
    text = lines(folder)
    (folder / JOURNAL).write_text("".join([text[0], *text[2:]]))


def _cut(folder: Path) -> None:
    (folder / JOURNAL).write_text("".join(lines(folder)[:3]))


def _cut_mid_line(folder: Path) -> None:
    text = "".join(lines(folder))
    (folder / JOURNAL).write_text(text[: len(text) - 40])


def _foreign(folder: Path) -> None:
    """The first line replaced by a line of another folder (another config: another first link)."""
    text = lines(folder)
    body = text[0].partition(" ")[2].rstrip("\n")
    text[0] = f"{link('0' * 32, body)} {body}\n"
    (folder / JOURNAL).write_text("".join(text))


@pytest.mark.parametrize(
    "damage, where",
    [
        (_edit, f"{JOURNAL}:2: the line does not follow"),
        (_swap, f"{JOURNAL}:1: the line does not follow"),
        (_duplicate, f"{JOURNAL}:4: the line does not follow"),
        (_drop, f"{JOURNAL}:2: the line does not follow"),
        (_cut, "3 whole lines where the manifest records 4"),
        (_cut_mid_line, "3 whole lines where the manifest records 4"),
        (_foreign, f"{JOURNAL}:1: the line does not follow"),
    ],
)
def test_a_damaged_journal_is_one_located_line_for_check_compare_and_resume(folder, damage, where):
    """status, which reads no rows, compares the journal's size with the one the run left (a swapped line or a
    foreign one of the same length is found by check, which status names)."""
    size = (folder / JOURNAL).stat().st_size
    damage(folder)
    for verb in ("check", "compare", "resume"):
        refused(cli(verb, folder), where)
    if (folder / JOURNAL).stat().st_size != size:
        refused(cli("status", folder), f"{JOURNAL}: holds")
    else:
        assert "mwurl check" in cli("status", folder).output


def test_a_line_recording_a_task_twice_is_named(folder):
    text = lines(folder)
    body = text[1].partition(" ")[2].rstrip("\n")
    text[2] = f"{link(text[1].partition(' ')[0], body)} {body}\n"  # the second line's task again, chained right
    (folder / JOURNAL).write_text("".join(text[:3]))
    manifest = read_manifest(folder)
    manifest["journal"] = {"lines": 3, "link": text[2].partition(" ")[0], "rows": manifest["journal"]["rows"]}
    write_manifest(folder, manifest)
    assert names(refused(cli("check", folder)), f"{JOURNAL}:3: the line records q-learning/open5/seed 1 a second time")


def _stopped(folder: Path, last: str) -> None:
    """As a run killed in the task `last` (before its first checkpoint) leaves the folder: the task's rows partly
    written and no journal line for it; the manifest still says running."""
    rewrite_journal(folder, lambda label: label != last, status="running")


def test_a_last_line_cut_short_by_a_kill_is_dropped_and_the_resume_is_exact(folder, made):
    _stopped(folder, "q-learning/tiny/seed 1")
    line = json.dumps({"task": "q-learning/tiny/seed 1"})
    with open(folder / JOURNAL, "a") as f:
        f.write(f"{'a' * 32} {line[:20]}")  # the kill came in the middle of its journal line
    code = cli("check", folder)
    assert code.exit_code == 1 and "cut short by a kill" in code.output, code.output
    assert cli("resume", folder, "--jobs", "1", "--quiet").exit_code == 0
    assert cli("check", folder).exit_code == 0
    for name in COMPARED:
        assert (folder / name).read_bytes() == (made / name).read_bytes()
    assert set(finished(folder)) == set(finished(made))


def test_lines_past_the_manifests_count_are_tasks_that_finished_after_its_last_write(folder, made):
    manifest = read_manifest(folder)
    text = lines(folder)
    manifest.update(status="running")
    manifest["journal"] = {"lines": 2, "link": text[1].partition(" ")[0], "rows": 0}
    write_manifest(folder, manifest)
    checked = cli("check", folder)
    assert checked.exit_code == 1 and "4 of 4 runs finished" in checked.output, checked.output
    assert cli("resume", folder, "--jobs", "1", "--quiet").exit_code == 0
    assert lines(folder) == text and read_manifest(folder)["journal"]["lines"] == 4
    for name in COMPARED:
        assert (folder / name).read_bytes() == (made / name).read_bytes()


def _as_format_3(folder: Path) -> None:
    """The folder as the mwurl before the journal wrote it: finished tasks listed in the manifest."""
    manifest = read_manifest(folder)
    manifest["tasks"] = {label: f.entry() for label, f in finished(folder).items()}
    manifest["format"] = 3
    del manifest["journal"]
    manifest.get("sizes", {}).pop(JOURNAL, None)
    (folder / JOURNAL).unlink()
    write_manifest(folder, manifest)


def test_a_folder_of_the_format_before_the_journal_checks_compares_and_resumes(folder, made, tmp_path):
    _as_format_3(folder)
    assert cli("check", folder).exit_code == 0
    assert cli("status", folder).exit_code == 0
    compared = cli("compare", folder, "--no-plots")
    assert compared.exit_code == 0 and "q-learning" in compared.output
    assert not (folder / JOURNAL).exists() and read_manifest(folder)["format"] == 3  # read-only: left as it was
    stopped = tmp_path / "stopped"
    shutil.copytree(made, stopped)
    _stopped(stopped, "q-learning/tiny/seed 1")
    _as_format_3(stopped)
    assert cli("resume", stopped, "--jobs", "1", "--quiet").exit_code == 0
    manifest = read_manifest(stopped)
    assert manifest["format"] == 4 and "tasks" not in manifest and len(lines(stopped)) == 4
    assert cli("check", stopped).exit_code == 0
    for name in COMPARED:
        assert (stopped / name).read_bytes() == (made / name).read_bytes()
