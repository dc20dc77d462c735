"""Figures as a reader sees them: a method's colour read from the drawn artists is the same in every figure of the
bundled configs, --no-plots draws nothing, and every format is a real file of its kind."""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from commands import cli
from conftest import ROOT
from matplotlib.colors import to_hex
from matplotlib.lines import Line2D

from mwurl_cli.face import drawing
from mwurl_cli.figures import draw
from mwurl_cli.figures.style import method_of

SMALL = ["--set", "episodes=30", "--set", "seeds=2", "--jobs", "1", "--quiet"]


def _entries(fig):
    """(label, colour) of every legend entry and labelled line of a drawn figure."""
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    for legend in legends:
        for handle, text in zip(legend.legend_handles, legend.get_texts(), strict=True):
            colour = handle.get_color() if isinstance(handle, Line2D) else handle.get_facecolor()
            yield text.get_text(), to_hex(colour, keep_alpha=False)
    for ax in fig.axes:
        for line in ax.get_lines():
            if not line.get_label().startswith("_"):
                yield line.get_label(), to_hex(line.get_color(), keep_alpha=False)


@pytest.mark.slow
def test_a_method_has_one_colour_in_every_figure_of_the_bundled_configs(tmp_path, monkeypatch):
    seen: dict[str, set[str]] = defaultdict(set)
    where: dict[str, set[str]] = defaultdict(set)
    saved = draw.save_figure

    def reading(fig, path):
        for label, colour in _entries(fig):
            name = label.split(" (")[0]  # "grid-experts (mean over n)" in a sweep's legend
            if method_of(name) in draw_methods:
                seen[method_of(name)].add(colour)
                where[method_of(name)].add(f"{path.parent.parent.name}/{path.name}")
        return saved(fig, path)

    from mwurl_cli.methods import REGISTRY

    draw_methods = set(REGISTRY)
    monkeypatch.setattr(draw, "save_figure", reading)
    monkeypatch.setattr(drawing, "FIGURE_WORKERS", 1)  # drawn here, where the patch sees each figure
    for config in ("quickstart", "all-methods", "study-eta"):
        result = cli("compare", str(ROOT / "configs" / f"{config}.yaml"), "--out", str(tmp_path), *SMALL)
        assert result.exit_code == 0, result.output
    assert {"q-learning", "actor-critic", "policy-experts", "grid-experts", "reward-experts"} <= set(seen)
    for method, colours in seen.items():
        assert len(colours) == 1, (method, colours)
        assert len(where[method]) >= 3, (method, where[method])  # drawn in several figures and folders
    colours = [next(iter(c)) for c in seen.values()]
    assert len(set(colours)) == len(colours), seen  # and no two methods share one


@pytest.mark.slow
def test_no_plots_draws_nothing_and_each_format_is_its_kind(tmp_path):
    config = ROOT / "configs" / "quickstart.yaml"
    assert cli("run", str(config), "--out", str(tmp_path), *SMALL).exit_code == 0
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    result = cli("compare", str(folder), "--no-plots", "--quiet")
    assert result.exit_code == 0 and "final return" in result.output, result.output
    assert not (folder / "plots").exists()
    result = cli("plot", str(folder), "--format", "pdf", "--format", "svg", "--format", "png")
    assert result.exit_code == 0, result.output
    files = sorted((folder / "plots").iterdir())
    stems = {p.stem for p in files if p.suffix in (".png", ".pdf", ".svg")}
    assert {"maze10-learning", "maze10-aggregates", "maze10-reliability", "maze10-policies"} <= stems
    magic = {".pdf": b"%PDF", ".png": b"\x89PNG", ".svg": b"<?xml"}
    for stem in stems:
        for suffix, head in magic.items():
            assert (folder / "plots" / f"{stem}{suffix}").read_bytes()[:5].startswith(head), (stem, suffix)
    svg = (folder / "plots" / "maze10-learning.svg").read_text()
    assert ">q-learning<" in svg  # text kept as text: a paper's editor can change it
    for stem in stems:  # every figure's numbers beside it
        with open(folder / "plots" / f"{stem}.csv") as f:
            assert len(list(csv.reader(f))) >= 2, stem
    with open(folder / "plots" / "maze10-aggregates.csv") as f:
        drawn = {(r["panel"], r["method"]): float(r["y"]) for r in csv.DictReader(f)}
    with open(folder / "evals.csv") as f:
        evals = [r for r in csv.DictReader(f) if r["method"] == "q-learning"]
    last = max(int(r["episode"]) for r in evals)
    finals = np.sort([float(r["value"]) for r in evals if int(r["episode"]) == last])
    assert drawn[("Mean", "q-learning")] == pytest.approx(finals.mean(), abs=1e-12)
    assert drawn[("Median", "q-learning")] == pytest.approx(np.median(finals), abs=1e-12)


def _limits(lines: dict[str, list[float]]):
    import matplotlib.pyplot as plt
    import numpy as np

    from mwurl_cli.figures.learning import _robust_limits

    fig, ax = plt.subplots(figsize=(2.3, 2))
    for name, ys in lines.items():
        ax.plot(ys, label=name)
    _robust_limits(ax, {k: np.array(v, dtype=float) for k, v in lines.items()})
    fig.canvas.draw()
    notes = [t for t in ax.texts if t.get_text().startswith("cut at the axis")]
    box, renderer = ax.get_window_extent(), fig.canvas.get_renderer()
    for t in notes:  # a note stays inside its own panel
        extent = t.get_window_extent(renderer)
        assert box.x0 - 1 <= extent.x0 and extent.x1 <= box.x1 + 1, t.get_text()
    plt.close(fig)
    return ax.get_ylim(), " ".join(t.get_text().replace("\n", " ") for t in notes)


def test_an_outlier_method_is_cut_at_the_axis_and_named_and_spread_methods_are_not():
    flat = [-20.0] * 10
    (lo, hi), note = _limits({"a": flat, "b": [-21.0] * 10, "c": [-19.0] * 10, "d": [-1400.0] * 10})
    assert lo > -40 and hi < -10 and "d (down to -1400)" in note  # the outlier would squash the other three
    (lo, hi), note = _limits({"mirror": [-7.0] * 10, "q-pi": [-11.6] * 10, "immediate": [-17.8] * 10})
    assert lo < -17.8 and hi > -7.0 and note == ""  # three methods spread evenly: every one is drawn
    (lo, hi), note = _limits({"a": flat, "b": [-1400.0] * 10})  # two methods: nothing to call the bulk
    assert lo < -1400 and note == ""


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """A small quickstart folder: seven figures, two of them a method's own."""
    base = tmp_path_factory.mktemp("quick")
    assert cli("run", str(ROOT / "configs" / "quickstart.yaml"), "--out", str(base), *SMALL).exit_code == 0
    (folder,) = [p for p in base.iterdir() if p.is_dir()]
    return folder


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.slow
def test_figures_drawn_by_worker_processes_are_the_figures_drawn_here(quick, tmp_path, monkeypatch):
    """The drawing processes make the same files, byte for byte (figures, their CSVs, the captions' index), as the
    main process drawing each figure itself."""
    assert cli("plot", str(quick), "--out", str(tmp_path / "workers")).exit_code == 0
    monkeypatch.setattr(drawing, "FIGURE_WORKERS", 1)
    assert cli("plot", str(quick), "--out", str(tmp_path / "here")).exit_code == 0
    workers, here = _files(tmp_path / "workers" / "plots"), _files(tmp_path / "here" / "plots")
    assert len([n for n in here if n.endswith(".png")]) == 7 and workers == here


@pytest.mark.slow
def test_every_figure_has_its_numbers_and_a_caption_that_says_what_it_shows(quick, tmp_path):
    import json

    assert cli("plot", str(quick), "--out", str(tmp_path)).exit_code == 0
    plots = tmp_path / "plots"
    index = json.loads((plots / "figures.json").read_text())
    pngs = sorted(p.name for p in plots.glob("*.png"))
    assert sorted(f for e in index["figures"] for f in e["files"]) == pngs
    for e in index["figures"]:
        assert (plots / f"{e['stem']}.csv").is_file(), e["stem"]
        words = e["caption"].split()
        assert len(words) >= 8 and e["caption"].endswith("."), e  # a sentence, not a file name
        assert e["stem"].replace("-", " ") not in e["caption"], e


@pytest.mark.slow
def test_the_report_shows_the_figures_drawn_from_the_folder_as_it_is_each_once(quick, tmp_path, spawn):
    """After `mwurl plot` the report draws nothing and embeds the folder's own figures, each once, under its
    caption; with a figure gone it draws them again for the page alone (and leaves the folder as it was)."""
    import base64
    import re
    import shutil

    folder = Path(shutil.copytree(quick, tmp_path / "folder"))
    assert cli("plot", str(folder)).exit_code == 0
    process = spawn("report", folder, "--out", tmp_path / "a.html")
    code, _, err = process.finish()
    assert code == 0 and "moment: ended" in process.lines and "moment: drawing" not in process.lines, err
    page = (tmp_path / "a.html").read_text()
    images = re.findall(r"data:image/png;base64,([^']+)'", page)
    own = {base64.b64encode(p.read_bytes()).decode() for p in (folder / "plots").glob("*.png")}
    assert len(images) == len(set(images)) == len(own) == 7 and set(images) == own
    captions = re.findall(r"<figcaption>([^<]+)</figcaption>", page)
    assert len(captions) == 7 and not [c for c in captions if c.endswith(".png") or len(c.split()) < 8]
    (folder / "plots" / "maze10-learning.png").unlink()
    process = spawn("report", folder, "--out", tmp_path / "b.html")
    code, _, err = process.finish()
    assert code == 0 and "moment: drawing" in process.lines, err
    assert not (folder / "plots" / "maze10-learning.png").exists()
    assert len(set(re.findall(r"data:image/png;base64,([^']+)'", (tmp_path / "b.html").read_text()))) == 7


@pytest.mark.slow
def test_no_text_of_any_figure_of_two_compared_folders_lies_outside_it(quick, tmp_path):
    """Everything a figure draws (legend entries, labels, titles, notes, tick labels) is inside the figure, in each
    figure of a comparison of two folders, whose labels are the longest (`policy-experts@q-star [B]`)."""
    import shutil

    from mwurl_cli.analysis.compare import compare_runs
    from mwurl_cli.figures.draw import KINDS
    from mwurl_cli.figures.jobs import figure_jobs
    from mwurl_cli.figures.style import RC, use_palette
    from mwurl_cli.methods import REGISTRY

    other = Path(shutil.copytree(quick, tmp_path / "other"))
    result = compare_runs([quick, other], tmp_path / "both")
    use_palette({spec.name: spec.colour for spec in REGISTRY.values()})
    jobs = figure_jobs(result.mazes, result.sweeps)
    assert len(jobs) >= 10 and any("policy-experts@q-star [B]" in c.label for m in result.mazes for c in m.curves)
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for job in jobs:
        with matplotlib.rc_context(RC):
            fig = KINDS[job.kind][0](job.data)
            canvas = FigureCanvasAgg(fig)
            canvas.draw()
            drawn, box = fig.get_tightbbox(canvas.get_renderer()), fig.bbox_inches  # in inches, what was drawn
            inside = box.x0 - 0.01 <= drawn.x0 and drawn.x1 <= box.x1 + 0.01 and box.y0 - 0.01 <= drawn.y0
            assert inside and drawn.y1 <= box.y1 + 0.01, (job.stem, drawn, box)
