"""The docs as a reader uses them: the README's length and its two commands, every file a page names, and the config
reference that is the CLI's own."""

from __future__ import annotations

import re

import pytest
from commands import cli
from conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "mazes" / "README.md"]
#: A path in backticks or a link that names one of the project's files.
NAMED = re.compile(r"`((?:docs|configs|mazes|benchmarks|tests|mwurl_cli|\.ci)/[\w./-]+)`|\]\(([^)#:]+)\)")


def test_the_readme_is_a_front_page_with_its_two_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    assert "pip install . && mwurl compare configs/quickstart.yaml" in text
    assert "<!-- test-command -->" in text and "python -m pytest" in text


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_file_a_page_names_is_there(page):
    missing = []
    for code, link in NAMED.findall(page.read_text()):
        name = code or link
        if "<" in name or "*" in name:
            continue  # a pattern (results/<name>-..., plots/*.png), not a file
        found = (ROOT / name).exists() if code else (page.parent / name).exists()
        if not found:
            missing.append(name)
    assert not missing, f"{page.name} names files that are not there: {missing}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_page_points_outside_the_project(page):
    assert "../shared" not in page.read_text()


def test_the_config_reference_is_what_mwurl_config_prints():
    out = cli("config", "--markdown")
    assert out.exit_code == 0, out.output
    page = (ROOT / "docs" / "config.md").read_text()
    tables = page[page.index("## config: top-level keys") :]
    assert tables.strip() == out.output.strip(), "docs/config.md is out of date: mwurl config --markdown makes it"


def folder_map() -> set[str]:
    """The modules docs/architecture.md's folder map lists, as paths under mwurl_cli/ (a folder's entries are
    indented below it; a line of bare file names lists several)."""
    page = (ROOT / "docs" / "architecture.md").read_text()
    block = page.split("## The folders", 1)[1].split("```", 2)[1]
    listed, parents = set(), []
    for line in block.splitlines()[2:]:  # after the fence's own line and mwurl_cli/
        if not line.strip():
            continue
        depth = (len(line) - len(line.lstrip())) // 2 - 1
        del parents[depth:]
        words = line.split()
        names = words if all(w.endswith(".py") for w in words) else words[:1]
        for name in names:
            if name.endswith("/"):
                parents.append(name)
            else:
                listed.add("".join(parents) + name)
    return listed


def test_the_folder_map_lists_every_module_and_nothing_else():
    """docs/architecture.md's map of the package against the tree: every module listed (a package's __init__.py
    only where it holds more than its docstring), every module listed there."""
    package = ROOT / "mwurl_cli"
    modules = {str(p.relative_to(package)) for p in package.rglob("*.py") if "__pycache__" not in p.parts}
    listed = folder_map()
    assert listed - modules == set(), "listed in docs/architecture.md but not in the package"
    missing = {
        m for m in modules - listed if not m.endswith("__init__.py") or "\nREGISTRY" in (package / m).read_text()
    }
    assert missing == set(), "modules docs/architecture.md's folder map does not list"
