"""One look for every figure: a colour per method name (the same in every figure, maze, folder and run), a line style
per variant of a method, fonts and sizes a paper's column takes, and the one place where figures are saved.

Colours are Paul Tol's "muted" scheme, distinguishable with the common colour-vision deficiencies, one per method
by its name (each method brings its own; `use_palette` installs them), never by its position in a figure, so a
method keeps its colour when another is added or removed. A variant of a method (`policy-experts@q-star`, or the
same method from another folder, `q-learning [run-b]`) has its method's colour and a line style of its own, chosen
by its name: variants read as one family, and past the ten colours it is the line style that tells entries apart.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402

from mwurl_cli import signals  # noqa: E402
from mwurl_cli.files import write_output  # noqa: E402

#: A colour per method, by its name: each method brings its own (`MethodSpec.colour`) and the face installs them all
#: before drawing (`use_palette`); figures names no method.
PALETTE: dict[str, str] = {}
#: Colours of labels the palette does not name, chosen by a hash of the name.
SPARE = ("#AA4499", "#555555")
#: Line styles of a method's variants (solid is the method itself), chosen by a hash of the variant's name.
DASHES = ((0, (5, 2)), (0, (1, 1.5)), (0, (6, 2, 1.5, 2)), (0, (11, 3)), (0, (3, 1.5, 1, 1.5, 1, 1.5)))
#: A marker per method, by its place among the installed methods (so it is the same in every figure): lines that lie
#: on each other stay told apart by their markers, which each line places at its own offset (`marks`).
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "p")
#: Widths in inches: one column of a two-column paper, and the whole page.
COLUMN, PAGE = 3.4, 7.0
#: Fonts and lines a paper takes at those widths (8 pt text, fonts embedded in PDF, text kept as text in SVG).
RC = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "figure.titlesize": 8.5,
    "lines.linewidth": 1.2,
    "axes.linewidth": 0.6,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.35,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "pdf.fonttype": 42,
    "svg.fonttype": "none",
    "savefig.dpi": 200,
}
OPTIMAL = {"color": "black", "lw": 0.8, "ls": (0, (4, 2)), "label": "optimal"}


@dataclass(frozen=True)
class Look:
    """How one method label is drawn: its colour and line style."""

    colour: str
    dashes: Any  # "-" or an (offset, pattern) pair
    marker: str = "o"

    def line(self) -> dict[str, Any]:
        """Keyword arguments of Axes.plot for this label."""
        return {"color": self.colour, "ls": self.dashes}

    def marked(self, k: int, n: int, points: int) -> dict[str, Any]:
        """Keyword arguments of Axes.plot for the k-th of n lines of `points` points, with its markers: about six
        a line, each line's shifted by k/n of the gap between them, so that lines on each other show every
        marker."""
        every = max(1, points // 6)
        return {
            **self.line(),
            "marker": self.marker,
            "markevery": (min(points - 1, every * k // max(n, 1) + every // 2), every),
            "ms": 3.2,
            "mec": "white",
            "mew": 0.4,
        }


def use_palette(colours: dict[str, str]) -> None:
    """Install the methods' colours (method name -> colour) for every figure drawn after."""
    PALETTE.clear()
    PALETTE.update(colours)


def method_of(label: str) -> str:
    """The method a label names: policy-experts@q-star and `policy-experts [run-b]` are policy-experts."""
    return label.partition(" [")[0].partition("@")[0]


def look(label: str) -> Look:
    """The colour of the label's method and, for a variant, a line style of its own."""
    method = method_of(label)
    colour = PALETTE.get(method) or SPARE[_hash(method) % len(SPARE)]
    place = list(PALETTE).index(method) if method in PALETTE else _hash(method)
    return Look(colour, "-" if label == method else DASHES[_hash(label) % len(DASHES)], MARKERS[place % len(MARKERS)])


def _hash(text: str) -> int:
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:4], "big")


def wrapped(text: str, width: float) -> str:
    """A title broken into lines that fit a figure `width` inches wide at the title's size."""
    import textwrap

    return "\n".join(textwrap.wrap(text, max(30, int(width * 15.5))))


def new_figure(width: float, height: float) -> Figure:
    """A figure of the given size in inches (see COLUMN, PAGE). Its panels are placed by `place`, with margins
    measured from the text they hold: matplotlib's constrained layout costs a second draw of every figure."""
    return Figure(figsize=(width, height))


#: Inches per character of a tick label and of a title (DejaVu Sans at RC's sizes), and per line of text.
CHAR, TITLE_CHAR, LINE = 0.056, 0.068, 0.155


def place(
    fig: Figure,
    *,
    left: float = 0.55,
    right: float = 0.12,
    top: float = 0.3,
    bottom: float = 0.42,
    wgap: float = 0.6,
    hgap: float = 0.45,
) -> None:
    """Place the figure's panels with these margins and gaps between them, in inches."""
    width, height = fig.get_size_inches()
    grid = fig.axes[0].get_subplotspec().get_gridspec() if fig.axes else None
    rows, cols = (grid.nrows, grid.ncols) if grid else (1, 1)
    panel_w = max(0.3, (width - left - right - wgap * (cols - 1)) / cols)
    panel_h = max(0.3, (height - top - bottom - hgap * (rows - 1)) / rows)
    fig.subplots_adjust(
        left=left / width,
        right=1 - right / width,
        top=1 - top / height,
        bottom=bottom / height,
        wspace=wgap / panel_w,
        hspace=hgap / panel_h,
    )


def place_row(
    fig: Figure, axes: list[Any], lefts: list[float], ratios: list[float], *, right: float, top: float, bottom: float
) -> None:
    """Place a row of panels, each with its own left margin in inches (room for its own tick labels) and a width
    in proportion to `ratios`, between the figure's top and bottom margins."""
    width, height = fig.get_size_inches()
    room = max(0.3 * len(axes), width - sum(lefts) - right)
    x = 0.0
    for ax, left, ratio in zip(axes, lefts, ratios, strict=True):
        x += left
        w = room * ratio / sum(ratios)
        ax.set_position((x / width, bottom / height, w / width, (height - top - bottom) / height))
        x += w


def count_axis(ax: Any) -> None:
    """An x axis of episodes or rounds: at most 5 whole-number ticks, 10,000 and up written 10k, 2.5M."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    def short(value: float, _pos: int) -> str:
        for size, suffix in ((1e6, "M"), (1e4, "k")):
            if abs(value) >= size:
                return f"{value / (size if suffix == 'M' else 1e3):g}{suffix}"
        return f"{value:g}"

    if ax.get_xscale() != "linear":
        return
    ax.xaxis.set_major_locator(MaxNLocator(nbins=5, integer=True))
    ax.xaxis.set_major_formatter(FuncFormatter(short))


def label_room(ax: Any) -> float:
    """Inches left of a panel that its y tick labels and y label take (from the ticks the locator puts in the
    panel's range: no drawing needed)."""
    lo, hi = sorted(ax.get_ylim())
    ticks = [t for t in ax.yaxis.get_major_locator().tick_values(lo, hi) if lo <= t <= hi]
    labels = [str(s) for s in ax.yaxis.get_major_formatter().format_ticks(ticks) if str(s)] if ticks else [""]
    shown = [label for label in labels if label] or [""]
    return 0.12 + CHAR * max(len(label) for label in shown) + (0.2 if ax.get_ylabel() else 0.0)


def title_lines(text: str) -> int:
    return text.count("\n") + 1 if text else 0


#: Whether bands are rasterized: in vector files (PDF, SVG) a band of thousands of points is one image; in a PNG,
#: where everything is pixels anyway, that would only cost a second rendering. `figures.draw` sets it per file.
VECTOR = {"on": False}


def save_figure(fig: Figure, path: Path) -> Path:
    """Write a figure whole (a stop or a full disk leaves the file that was there, or none); the one place where
    figures are saved (and where a Ctrl-C stops the drawing)."""
    with matplotlib.rc_context(RC):
        write_output(path, lambda tmp: fig.savefig(tmp, format=path.suffix[1:]), "figure")
    signals.check()
    return path
