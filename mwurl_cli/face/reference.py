"""The reference a user looks things up in: `mwurl methods [NAME]` (every method's parameters) and `mwurl config`
(every key of a config, the maze format); docs/config.md is `mwurl config --markdown`, so the two never differ."""

from __future__ import annotations

import difflib
from typing import Any

import yaml
from rich.console import Console
from rich.table import Table
from rich.text import Text

from mwurl_cli.config.claims import MEASURES
from mwurl_cli.config.load import TOP_KEYS, Settings, to_plain
from mwurl_cli.config.sweep import METRICS
from mwurl_cli.errors import MwurlError
from mwurl_cli.methods import REGISTRY
from mwurl_cli.model.maze import ALPHABET
from mwurl_cli.model.mdp import Dynamics, Rewards
from mwurl_cli.params import checks_of, fields_of

Row = tuple[str, str, str, str]  # key, default, accepted values, meaning


def shown(value: Any) -> str:
    """A default as a config writes it: one line of YAML."""
    text = yaml.safe_dump(to_plain(value), default_flow_style=True, width=10_000, sort_keys=False)
    return text.strip().removesuffix("...").strip()


def rows_of(cls: type, prefix: str = "") -> list[Row]:
    """A parameter dataclass's fields as reference rows (its defaults, checks and one-line docs)."""
    checks = checks_of(cls)
    return [
        (prefix + name, shown(f.default), checks[name].describe(), f.metadata["doc"])
        for name, f in fields_of(cls).items()
    ]


def method_sections(names: list[str] | None = None) -> list[tuple[str, list[Row]]]:
    """(title, rows) per method: all of them, or those named (a name that is not a method: one MwurlError)."""
    for name in names or []:
        if name.partition("@")[0] not in REGISTRY:
            near = difflib.get_close_matches(name, list(REGISTRY), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise MwurlError(f"mwurl methods {name}: no such method{hint} (methods: {', '.join(REGISTRY)})")
    specs = [REGISTRY[n.partition("@")[0]] for n in names] if names else list(REGISTRY.values())
    return [(f"{spec.name} — {spec.summary}", rows_of(spec.params)) for spec in specs]


#: The keys of a config that are no scalar setting, in the order of TOP_KEYS.
STRUCTURED: dict[str, Row] = {
    "name": (
        "name",
        "the config file's name",
        "text: one folder name",
        "name of the run; the results folder is results/<name>-<timestamp>",
    ),
    "mazes": (
        "mazes",
        "(required)",
        "a maze file, a folder or glob of maze files, gym:ID?key=value&..., a maze family (see mazes below), or a "
        "list of them",
        "the mazes every method runs on; a path is found in the working directory, the config's folder or its parent",
    ),
    "suite": (
        "suite",
        "true with a folder, glob or family of mazes, else false",
        "true | false",
        "compared across its mazes: mwurl compare leads with the aggregates over mazes (--per-maze: each maze's too)",
    ),
    "dynamics": ("dynamics", "{}", "a mapping (see dynamics below)", "how the agent moves on a maze file"),
    "rewards": ("rewards", "{}", "a mapping (see rewards below)", "the reward of a transition on a maze file"),
    "seeds": (
        "seeds",
        "1",
        "a count (1 to 100000) or a list of distinct indices >= 0",
        "the seed indices: a count N is 0..N-1; seed k draws from SeedSequence([seed, k])",
    ),
    "methods": (
        "methods",
        "(required)",
        "a mapping of method names (or name@variant) to their parameters",
        "the methods to run; mwurl methods NAME lists a method's parameters",
    ),
    "sweep": ("sweep", "null", "a mapping (see sweep below)", "turns the config into a parameter study"),
    "claims": (
        "claims",
        "[]",
        "a list of claims (see claims below)",
        "published results the run reproduces: mwurl compare prints each beside mwurl's number, with its rule",
    ),
}

FAMILY: list[Row] = [
    (f"mazes[].{key}", str(default), accepts, "")
    for key, default, accepts in (
        ("family", "(required)", "perfect (one path between any two cells), rooms (k x k rooms), open (holes)"),
        ("size", "(required)", "WIDTHxHEIGHT, such as 11x11 (odd sides for perfect and rooms)"),
        ("count", 1, "how many mazes, 1 to 10,000 (2 million cells in all); named FAMILY-WxH-sSEED-INDEX"),
        ("seed", 0, "a whole number from 0: maze i draws from SeedSequence([seed, i])"),
        ("extra", 0, "perfect, rooms: the fraction of remaining inner walls (of doorways) opened, 0 to 1"),
        ("rooms", 2, "rooms: k, for k x k rooms"),
        ("holes", 0.2, "open: the chance of a hole in each cell, 0 to 1"),
        ("start", "corner", "corner (top left) or random"),
        ("goal", "corner", "corner (bottom right), far (farthest from the start) or random"),
    )
]

CLAIMS: list[Row] = [
    ("claims[].what", "(required)", "text", "what the claim says; {name} is filled in from `each`"),
    ("claims[].source", "(required)", "text", "where it is published: the figure, table or page"),
    ("claims[].method", "(required)", "a method of the config", "whose number it is"),
    ("claims[].maze", "the config's one maze", "a maze's name", "on which maze (needed with several)"),
    (
        "claims[].at",
        "{}",
        "a mapping of swept keys to values",
        "in a sweep: the point (alpha: 0.5 for methods.M.alpha)",
    ),
    ("claims[].each", "{}", "a mapping of names to lists", "one claim per combination of the values"),
    *[(f"claims[].measure: {name}", "", "", doc) for name, doc in MEASURES.items()],
    ("claims[].episodes", "", "[first, last]", "online_return: the episodes averaged, first to last - 1"),
    ("claims[].steps", "", "an integer >= 1", "episodes_within: the time steps counted"),
    ("claims[].of", "deployed", "deployed | optimal | uniform", "value: whose exact value"),
    ("claims[].file, column, bound", "", "a log file and two of its columns", "rows_above: rows with column > bound"),
    ("claims[].published", "(or than)", "a number", "the published number"),
    ("claims[].than", "", "{method, at}", "an ordering: the measure compared with that one's"),
    ("claims[].holds", "above", "above | same", "an ordering: above the other by the tolerance, or within it"),
    (
        "claims[].tolerance",
        "{se: 3}",
        "{se: k, read: r} | {sd: k, read: r} | {exact: r}",
        "within k standard errors of mwurl's mean (the source averages many runs) or k standard deviations of one "
        "seed (the source is one run), plus r (the precision a figure is read to); exact: within r (its rounding)",
    ),
]

SWEEP: list[Row] = [
    ("sweep.method", "grid", "grid | random", "every combination of the values, or `samples` random draws"),
    ("sweep.samples", "(random only)", "an integer >= 1", "the points a random sweep draws"),
    ("sweep.seed", "0", "an integer >= 0", "the seed of a random sweep's draws"),
    (
        "sweep.params",
        "(required)",
        "dotted keys (as --set takes them) -> a list of values, or (random) {min, max, log, int}",
        "what to sweep; keys under methods.NAME. sweep that method alone",
    ),
    (
        "sweep.select.metric",
        "auc",
        " | ".join(METRICS),
        "; ".join(f"{k}: {v}" for k, v in METRICS.items()),
    ),
    (
        "sweep.select.test_seeds",
        "(required with select)",
        "a count or a list of seed indices",
        "each method's best point is rerun on these seeds, which never overlap the tuning seeds",
    ),
]

MAZE: list[Row] = [
    ("#", "", "wall", "outside the grid counts as wall; a move into a wall leaves the agent in place"),
    (". or F", "", "free cell", "F is read as . so that FrozenLake maps load unchanged"),
    ("S", "", "start", "exactly one"),
    ("G", "", "goal", "one or more; entering one ends the episode"),
    ("H", "", "hole", "entering one ends the episode"),
    ("C", "", "cliff", "entering one costs rewards.cliff, then back to S (dynamics.cliff: teleport) or the end"),
]


def config_sections() -> list[tuple[str, list[Row]]]:
    """(title, rows) of every part of a config, and of the maze format."""
    settings = {row[0]: row for row in rows_of(Settings)}
    top = [STRUCTURED.get(k) or settings[k] for k in TOP_KEYS]
    return [
        ("config: top-level keys", top),
        ("dynamics", rows_of(Dynamics, "dynamics.")),
        ("rewards", rows_of(Rewards, "rewards.")),
        ("sweep", SWEEP),
        ("claims", CLAIMS),
        ("mazes: a family of mazes, made from a seed (mwurl maze generate writes the same files)", FAMILY),
        (f"maze files: one row of cells per line ({' '.join(ALPHABET)})", MAZE),
    ]


def print_sections(sections: list[tuple[str, list[Row]]], headers: tuple[str, ...]) -> None:
    console = Console()
    for title, rows in sections:
        table = Table(title=title, title_justify="left")
        for col in headers:
            table.add_column(col, overflow="fold")
        for row in rows:
            table.add_row(*(Text(cell) for cell in row))  # as text: `[seed, k]` is no markup
        console.print(table)


def markdown(sections: list[tuple[str, list[Row]]], headers: tuple[str, ...]) -> str:
    """The sections as Markdown tables (docs/config.md)."""
    out = []
    for title, rows in sections:
        out += [f"## {title}", "", "| " + " | ".join(headers) + " |", "| " + " | ".join("---" for _ in headers) + " |"]
        out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
        out.append("")
    return "\n".join(out)


def _cell(text: str) -> str:
    """A table cell: its bars escaped, and its <placeholders> too (Markdown would read them as HTML and hide them)."""
    return text.replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;") if text else ""
