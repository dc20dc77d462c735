"""YAML + dotted overrides -> a validated, frozen `Config`; every check of user input lives here."""

from __future__ import annotations

import dataclasses
import difflib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from mwurl_cli.config.claims import check_claims
from mwurl_cli.config.suite import expand, family_of, generated, is_many, written
from mwurl_cli.errors import CONTROL, MwurlError, printable
from mwurl_cli.methods import REGISTRY, Setting
from mwurl_cli.model.gym_import import GymSource, is_gym, parse_source, time_limit
from mwurl_cli.model.mdp import Dynamics, Rewards
from mwurl_cli.params import Check, Loader, checks_of, coerce, fields_of, load_yaml, param, shown

#: Bounds on what a config may ask for, so that `check` refuses a run that could not fit in memory or finish, and
#: no return can overflow: a config is data, and a typo (1e12 for 1e2) must not take the machine down.
CONFIG_BYTES_MAX = 1_000_000  # the config file's text
YAML_NODES_MAX = 100_000  # values after YAML aliases (&a / *a) are expanded
EPISODES_MAX = 100_000_000  # episodes per task (each a row of episodes.csv)
MAX_STEPS_MAX = 10_000_000  # the episode length limit, also the horizon of exact evaluation
SEEDS_MAX = 100_000
STEPS_MAX = 10**12  # episodes x max_steps: environment steps one task may take
HORIZON_STATES_MAX = 10**10  # max_steps x states: the work of one exact evaluation
#: Tasks (mazes x methods x seeds, summed over a sweep's points and its test stage): each is a line of the manifest
#: and a few kilobytes of the plan, so this bounds what `check` and a run hold before anything runs.
TASKS_MAX = 100_000
#: Where a results folder keeps the resolved config it was run with.
CONFIG_YAML = "config.yaml"


@dataclass(frozen=True)
class Settings:
    """The top-level scalars of a config."""

    name: str = param("run", "name of the run; the results folder is results/<name>-<timestamp>", Check())
    gamma: float = param(
        1.0, "discount factor in [0, 1]; 1 is the undiscounted return within max_steps", Check(0.0, 1.0)
    )
    episodes: int = param(500, "episodes per method, maze and seed", Check(1, EPISODES_MAX))
    max_steps: int = param(
        200,
        "episode length limit H; truncation, not termination; also the horizon of exact evaluation",
        Check(1, MAX_STEPS_MAX),
    )
    seed: int = param(0, "base seed; seed k of the run draws from SeedSequence([seed, k])", Check(0, 2**63 - 1))
    cluster: str | None = param(
        None,
        "run the tasks on a Dask cluster: tcp://host:port, a scheduler file (.json) or local:N; --cluster wins "
        "(where a run runs never changes its numbers, so the results folder does not record it)",
        Check(),
    )
    eval_every: Any = param(
        10,
        "evaluate the current policy exactly every this many episodes (and at 0 and the end), or {log: N}: about N "
        "points spread logarithmically over the run (and 0 and the end), for long runs",
        Check(kind="schedule"),
    )


@dataclass(frozen=True)
class Config:
    """A validated experiment: mazes x methods x seeds, with the model and the run's length."""

    name: str
    mazes: tuple[Path | GymSource, ...]  # a maze file, or a gym: environment
    dynamics: Dynamics
    rewards: Rewards
    gamma: float
    episodes: int
    max_steps: int
    seeds: tuple[int, ...]
    seed: int
    eval_every: Any  # an int, or ("log", N)
    methods: tuple[tuple[str, Any], ...]
    cluster: str | None = None
    source: str = "<config>"
    warnings: tuple[str, ...] = ()
    sweep: Any = None  # the sweep: block as written (plain data), or None
    points: tuple[Any, ...] = ()  # a sweep's points (sweep.Point), tuning and test; () for a plain run
    claims: tuple[dict[str, Any], ...] = ()  # the published results it reproduces (see `config.claims`)
    maze_entries: tuple[Any, ...] = ()  # the mazes: entries as config.yaml records them (files, gym:, families)
    suite: bool = False  # compared across its mazes (a folder, a glob or a family of mazes, or suite: true)

    @property
    def method_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.methods)

    def params_of(self, method: str) -> Any:
        """The parameter dataclass of one method of this config."""
        return dict(self.methods)[method]


VARIANT = re.compile(r"[A-Za-z0-9_-]{1,40}")
NAME = re.compile(r"[^/\\\0.][^/\\\0]{0,99}")  # one folder name: no separator, not hidden, not . or ..
TOP_KEYS = (
    "name",
    "mazes",
    "suite",
    "dynamics",
    "rewards",
    "gamma",
    "episodes",
    "max_steps",
    "seeds",
    "seed",
    "eval_every",
    "methods",
    "sweep",
    "claims",
    "cluster",
)


class Where:
    """Where each dotted key of the raw config came from: file:line:col, or the override that set it."""

    def __init__(self, source: str, node: yaml.Node | None):
        self.source = source
        self.keys: dict[tuple[str, ...], str] = {}
        self.values: dict[tuple[str, ...], str] = {}
        if node is not None:
            self._walk(node, ())

    def _walk(self, node: yaml.Node, path: tuple[str, ...]) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                sub = (*path, str(k.value))
                if sub in self.keys:
                    raise MwurlError(f"{self._mark(k)}: duplicate key {'.'.join(sub)!r} (first at {self.keys[sub]})")
                self.keys[sub] = self._mark(k)
                self.values[sub] = self._mark(v)
                self._walk(v, sub)

    def _mark(self, node: yaml.Node) -> str:
        return f"{self.source}:{node.start_mark.line + 1}:{node.start_mark.column + 1}"

    def set_origin(self, path: tuple[str, ...], origin: str) -> None:
        for i in range(1, len(path) + 1):
            self.keys.setdefault(path[:i], origin)
        self.keys[path] = self.values[path] = origin

    def key(self, path: tuple[str, ...]) -> str:
        return self.keys.get(path) or self.value(path[:-1])

    def value(self, path: tuple[str, ...]) -> str:
        while path and path not in self.values:
            path = path[:-1]
        return self.values.get(path, self.source)


def load_config(path: str | Path, overrides: list[str] = (), options: dict[str, Any] | None = None) -> Config:
    """Read a YAML config, apply `--set K=V` overrides and CLI options (dotted key -> value), and validate it.
    A `sweep:` block is kept as written (`Config.sweep`); `sweep.load_study` makes its points."""
    text, base_dir = read_config_text(path)
    return parse_config(text, str(path), overrides, options, base_dir=base_dir)


def read_config_text(path: str | Path) -> tuple[str, Path]:
    p = Path(path)
    if not p.is_file():
        raise MwurlError(f"{p}: {'is a directory, not a config file' if p.is_dir() else 'no such config file'}")
    try:
        return p.read_text(encoding="utf-8"), p.parent
    except UnicodeDecodeError:
        raise MwurlError(f"{p}: not UTF-8 text") from None


def parse_config(
    text: str,
    source: str = "<config>",
    overrides: list[str] = (),
    options: dict[str, Any] | None = None,
    base_dir: Path = Path("."),
) -> Config:
    """Validate config text; every problem raises MwurlError naming the file, line and column or the override."""
    raw, where = parse_raw(text, source, overrides, options)
    return validate_raw(raw, where, base_dir)


def parse_raw(
    text: str, source: str, overrides: list[str] = (), options: dict[str, Any] | None = None
) -> tuple[dict, Where]:
    """The config's YAML as plain data with the overrides applied, and where each key came from."""
    if len(text) > CONFIG_BYTES_MAX:
        raise MwurlError(f"{source}: {len(text)} characters; a config holds at most {CONFIG_BYTES_MAX}")
    try:
        node = yaml.compose(text, Loader=Loader)
        _bounded(node, source)
        raw = load_yaml(text)
    except RecursionError:
        raise MwurlError(f"{source}: nested too deeply to be a config") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        if "nesting depth" in problem:  # libyaml's own bound (see params.SafeLoader)
            raise MwurlError(f"{where}: nested too deeply to be a config") from None
        raise MwurlError(f"{where}: YAML syntax error: {problem}") from None
    if raw is None:
        raise MwurlError(f"{source}: the config is empty; it needs at least `mazes:` and `methods:`")
    where = Where(source, node)
    if not isinstance(raw, dict):
        raise MwurlError(
            f"{source}:1:1: the config must be a mapping of keys ({', '.join(TOP_KEYS)}), not a {type(raw).__name__}"
        )
    for expr in overrides:
        key, value = parse_override(expr)
        assign_key(raw, key, value, where, f"--set {expr if len(expr) <= 80 else expr[:60] + '...'}")
    for dotted, value in (options or {}).items():
        if value is not None:
            assign_key(raw, tuple(dotted.split(".")), value[0], where, value[1])
    return raw, where


def validate_raw(raw: dict, where: Where, base_dir: Path, strict_claims: bool = True) -> Config:
    """The Config of raw config data (see `parse_raw`); a `sweep:` block is kept as written, a `claims:` block
    checked against the config's methods, mazes and swept keys (see `config.claims`; not `strict_claims`: a
    results folder's config, whose claims may name a method the run left out)."""
    block = raw.get("sweep")
    config = _validate({k: v for k, v in raw.items() if k not in ("sweep", "claims")}, where, base_dir)
    if block is not None:
        config = dataclasses.replace(config, sweep=block)
    if "claims" in raw:
        swept = {str(k) for k in (block.get("params") or {})} if isinstance(block, dict) else set()
        stems = tuple(m.stem for m in config.mazes)
        at = where.value(("claims",))
        claims = check_claims(raw["claims"], at, config.method_names, stems, swept, strict_claims)
        config = dataclasses.replace(config, claims=claims)
    return config


def _bounded(root: yaml.Node | None, source: str) -> None:
    """Refuse a YAML graph that refers to itself or expands to more than YAML_NODES_MAX values through aliases."""
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()

    def size(node: yaml.Node) -> int:
        if id(node) in sizes:
            return sizes[id(node)]
        if id(node) in open_nodes:
            mark = node.start_mark
            raise MwurlError(
                f"{source}:{mark.line + 1}:{mark.column + 1}: a YAML alias refers to a value that contains it"
            )
        open_nodes.add(id(node))
        children = (
            [n for pair in node.value for n in pair]
            if isinstance(node, yaml.MappingNode)
            else node.value
            if isinstance(node, yaml.SequenceNode)
            else []
        )
        total = 1
        for child in children:
            total += size(child)
            if total > YAML_NODES_MAX:
                raise MwurlError(
                    f"{source}: expands to more than {YAML_NODES_MAX} values through YAML aliases "
                    "(&name / *name); a config is far smaller"
                )
        open_nodes.discard(id(node))
        sizes[id(node)] = total
        return total

    if root is not None:
        size(root)


def parse_override(expr: str) -> tuple[tuple[str, ...], Any]:
    """`a.b.c=value` -> (("a", "b", "c"), value parsed as a YAML scalar or flow list, never evaluated)."""
    key, sep, text = expr.partition("=")
    parts = tuple(key.strip().split("."))
    if not sep or not all(parts):
        raise MwurlError(
            f"--set {expr}: expected KEY=VALUE with a dotted KEY, such as --set methods.q-learning.alpha=0.2"
        )
    try:
        value = load_yaml(text) if text.strip() else None
    except yaml.YAMLError:
        raise MwurlError(f"--set {expr}: the value {text!r} is not a YAML scalar or list") from None
    if isinstance(value, dict):
        raise MwurlError(f"--set {expr}: set one key at a time (got a mapping)")
    return parts, value


def assign_key(raw: dict, path: tuple[str, ...], value: Any, where: Where, origin: str) -> None:
    node = raw
    for i, part in enumerate(path[:-1]):
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise MwurlError(f"{origin}: {'.'.join(path[: i + 1])} is not a mapping, so it has no key {path[i + 1]!r}")
        node = nxt
    node[path[-1]] = value
    where.set_origin(path, origin)


def _unknown(key: Any, valid: list[str], path: tuple[str, ...], where: Where, what: str = "key") -> MwurlError:
    near = difflib.get_close_matches(str(key), valid, n=1)
    hint = f"; did you mean {near[0]!r}?" if near else ""
    dotted = ".".join((*path, str(key)))
    return MwurlError(f"{where.key((*path, str(key)))}: unknown {what} {dotted!r}{hint} (valid: {', '.join(valid)})")


def validate_section(cls: type, raw: Any, path: tuple[str, ...], where: Where) -> Any:
    """Build the parameter dataclass `cls` from a raw mapping, checking every key and value."""
    if raw is None:
        raw = {}
    dotted = ".".join(path)
    if not isinstance(raw, dict):
        raise MwurlError(f"{where.value(path)}: {dotted} must be a mapping of keys, not {raw!r}")
    checks = checks_of(cls)
    for key in raw:
        if key not in checks:
            raise _unknown(key, list(checks), path, where)
    kwargs = {}
    for name, check in checks.items():
        if check.kind == "section":
            continue
        if name in raw:
            value, why = coerce(raw[name], check)
            if why:
                raise MwurlError(f"{where.value((*path, name))}: {'.'.join((*path, name))} {why}")
            kwargs[name] = value
    for name, check in checks.items():
        if check.kind == "section":  # parameters of another method, named by a sibling field (reward-experts' learner)
            owner = kwargs.get(check.section_of, fields_of(cls)[check.section_of].default)
            kwargs[name] = validate_section(REGISTRY[owner].params, raw.get(name), (*path, name), where)
    try:
        return cls(**kwargs)
    except ValueError as e:
        raise MwurlError(f"{where.value(path)}: {dotted}: {e}") from None


def _validate(raw: dict, where: Where, base_dir: Path) -> Config:
    for key in raw:
        if key not in TOP_KEYS:
            raise _unknown(key, list(TOP_KEYS), (), where)
    settings = validate_section(Settings, {k: raw[k] for k in fields_of(Settings) if k in raw}, (), where)
    dynamics = validate_section(Dynamics, raw.get("dynamics"), ("dynamics",), where)
    rewards = validate_section(Rewards, raw.get("rewards"), ("rewards",), where)
    mazes, entries, many = _mazes(raw.get("mazes"), where, base_dir)
    suite = raw.get("suite", many)
    if not isinstance(suite, bool):
        raise MwurlError(f"{where.value(('suite',))}: suite must be true or false, not {suite!r}")
    if "max_steps" not in raw and (limit := _gym_max_steps(mazes, where)) is not None:
        settings = dataclasses.replace(settings, max_steps=limit)
    seeds = _seeds(raw.get("seeds", 1), where)
    methods_raw = raw.get("methods")
    if not isinstance(methods_raw, dict) or not methods_raw:
        raise MwurlError(
            f"{where.value(('methods',))}: methods must map at least one method name to its parameters "
            f"(methods: {{q-learning: {{alpha: 0.1}}}}); available: {', '.join(REGISTRY)}"
        )
    methods = _methods(methods_raw, where, base_dir)
    settings = _checked_sizes(settings, raw, where, (len(mazes), len(methods), len(seeds)))
    _refused(methods, settings, where)
    warnings = tuple(
        f"{where.value(('methods', name, field))}: methods.{name}.{field} {message}"
        for name, params in methods
        for field, message in REGISTRY[base_method(name)].warnings(params)
    )
    if all(isinstance(m, GymSource) for m in mazes) and ("dynamics" in raw or "rewards" in raw):
        key = "dynamics" if "dynamics" in raw else "rewards"
        warnings += (
            f"{where.key((key,))}: {key} applies to maze files; every maze here is a gym: environment, which "
            "brings its own (set them through its make kwargs, e.g. gym:FrozenLake-v1?is_slippery=false)",
        )
    elif settings.gamma == 1.0 and rewards.step >= 0:
        warnings += (
            f"{where.value(('gamma',))}: gamma = 1 with no cost per step (rewards.step = {rewards.step:g}): "
            "every action that does not end the episode badly is optimal in the long run, so a learner's "
            "greedy policy need not head for the goal; use gamma < 1 (such as 0.99) or a negative step reward",
        )
    return Config(
        mazes=mazes,
        maze_entries=entries,
        suite=suite,
        dynamics=dynamics,
        rewards=rewards,
        seeds=seeds,
        methods=tuple(methods),
        source=where.source,
        warnings=warnings,
        **dataclasses.asdict(settings),
    )


def _checked_sizes(settings: Settings, raw: dict, where: Where, sizes: tuple[int, int, int]) -> Settings:
    """The bounds of one run (its tasks: mazes x methods x seeds; one task's steps) and its name (default: the
    config file's)."""
    mazes, methods, seeds = sizes
    if mazes * methods * seeds > TASKS_MAX:
        raise MwurlError(
            f"{where.value(('seeds',))}: {mazes} maze(s) x {methods} method(s) x {seeds} seed(s) = "
            f"{mazes * methods * seeds} tasks; a run holds at most {TASKS_MAX} (use fewer seeds or methods, or "
            "split the study)"
        )
    if "name" not in raw:
        settings = dataclasses.replace(settings, name=Path(where.source).stem)
    if found := CONTROL.search(settings.name):
        raise MwurlError(
            f"{where.value(('name',))}: name holds the control character {printable(found.group())} (at "
            f"character {found.start() + 1}); a name is shown on terminals and pages, so it must be plain text"
        )
    if not NAME.fullmatch(settings.name):
        raise MwurlError(
            f"{where.value(('name',))}: name {settings.name!r} must be one folder name of at most 100 "
            "characters, without / or \\ and not starting with . (it names <name>-<timestamp> under --out)"
        )
    if settings.episodes * settings.max_steps > STEPS_MAX:
        raise MwurlError(
            f"{where.value(('episodes',))}: episodes x max_steps = {settings.episodes * settings.max_steps:.3g} "
            f"steps per task; at most {STEPS_MAX:.0e}"
        )
    return settings


def _refused(methods: list[tuple[str, Any]], settings: Settings, where: Where) -> None:
    """A method's refusal of the run's setting (MethodSpec.refuse), at the place of the key it names."""
    setting = Setting(settings.gamma, settings.max_steps, settings.episodes)
    for name, params in methods:
        refuse = REGISTRY[base_method(name)].refuse
        for key, message in refuse(params, setting) if refuse else ():
            path = ("methods", name, key) if key in fields_of(type(params)) else (key,)
            raise MwurlError(f"{where.value(path)}: {'.'.join(path)}: {message}")


def select_methods(config: Config, names: list[str]) -> Config:
    """Keep only the named methods (`--method`): a config key (q-learning, policy-experts@q-star) or a registered
    name, which keeps all its variants or, when the config has none, runs it with its defaults."""
    chosen: dict[str, Any] = {}
    for name in names:
        matches = [(k, p) for k, p in config.methods if k == name or k.partition("@")[0] == name]
        if not matches and name in REGISTRY:
            matches = [(name, REGISTRY[name].params())]
        if not matches:
            valid = list(dict.fromkeys([*config.method_names, *REGISTRY]))
            near = difflib.get_close_matches(name, valid, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise MwurlError(f"--method {name}: unknown method{hint} (valid: {', '.join(valid)})")
        chosen.update(matches)
    setting = Setting(config.gamma, config.max_steps, config.episodes)
    for key, params in chosen.items():
        refuse = REGISTRY[base_method(key)].refuse
        for field, message in refuse(params, setting) if refuse else ():
            raise MwurlError(f"--method {key}: {field}: {message}")
    return dataclasses.replace(config, methods=tuple(chosen.items()))


def _methods(methods_raw: dict, where: Where, base_dir: Path) -> list[tuple[str, Any]]:
    """The config's methods, each key a registered name (or name@variant) with its validated parameters."""
    methods = []
    for name, params in methods_raw.items():
        base, _, variant = str(name).partition("@")
        if base not in REGISTRY:
            raise _unknown(base, list(REGISTRY), ("methods",), where, what="method")
        if "@" in str(name) and not VARIANT.fullmatch(variant):
            raise MwurlError(
                f"{where.key(('methods', str(name)))}: method variant {name!r} needs a label of at most 40 "
                "letters, digits, - or _ after the @, such as policy-experts@q-star"
            )
        validated = validate_section(REGISTRY[base].params, params, ("methods", str(name)), where)
        methods.append((str(name), _resolve_paths(validated, base_dir)))
    return methods


def _resolve_paths(params: Any, base_dir: Path) -> Any:
    """A method's file parameters (Check path=True) found like mazes: the working directory first, then the config's
    folder; kept absolute, so that a later resume finds them."""
    changes = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if checks_of(type(params))[f.name].path and value and not Path(value).is_absolute():
            found = next((c for c in (Path(value), base_dir / value) if c.exists()), Path(value))
            changes[f.name] = str(found.resolve())
    return dataclasses.replace(params, **changes) if changes else params


def base_method(name: str) -> str:
    """The registered method of a config key: policy-experts@q-star -> policy-experts."""
    return name.partition("@")[0]


def _mazes(value: Any, where: Where, base_dir: Path) -> tuple[tuple[Path | GymSource, ...], tuple[Any, ...], bool]:
    """The mazes an entry names, the entries as config.yaml records them, and whether they make a suite (a folder,
    a glob or a family among them; see `config.suite`)."""
    here = where.value(("mazes",))
    if isinstance(value, str | dict):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str | dict) for v in value):
        raise MwurlError(
            f"{here}: mazes must be a maze file, a folder or glob of them, a gym:ID environment, a maze family or a "
            "list of them (mazes: [mazes/maze10.txt, suite/*.txt, {family: perfect, size: 11x11, count: 50}])"
        )
    paths: list[Path | GymSource] = []
    entries: list[Any] = []
    many = False
    for text in value:
        if isinstance(text, dict):
            family = family_of(text, here)
            paths += generated(family, here)
            entries.append(written(family))
            many = True
        elif is_gym(text):
            paths.append(parse_source(text, here))
            entries.append(str(paths[-1]))
        elif is_many(text):
            found = expand(text, base_dir, here)
            paths += found
            entries += [str(p) for p in found]
            many = True
        else:
            paths.append(_maze_file(text, base_dir, here))
            entries.append(str(paths[-1]))
    stems = [p.stem for p in paths]
    for stem in stems:
        _check_stem(stem, where)
    for stem in stems:
        if stems.count(stem) > 1:
            raise MwurlError(f"{here}: two mazes are named {stem!r}; maze file names must differ")
    return tuple(paths), tuple(entries), many


def _maze_file(text: str, base_dir: Path, here: str) -> Path:
    candidates = [Path(text)] if Path(text).is_absolute() else [Path(text), base_dir / text, base_dir.parent / text]
    found = next((c for c in candidates if c.exists()), None)
    if found is None:
        tried = " or ".join(str(c) for c in dict.fromkeys(candidates))
        raise MwurlError(f"{here}: maze file {text!r} not found (looked for {tried})")
    return found.resolve()


#: The longest maze file name (without .txt) a config takes: it names the maze's figures (<maze>-<method>-<what>.png),
#: which must stay within the 255 bytes a file name may have.
STEM_MAX = 100


def _check_stem(stem: str, where: Where) -> None:
    """A maze's name (its file's stem) keys its rows and names its figures: plain text, at most STEM_MAX bytes."""
    if found := CONTROL.search(stem):
        raise MwurlError(
            f"{where.value(('mazes',))}: maze file name {printable(stem)!r} holds the control character "
            f"{printable(found.group())}; rename the file"
        )
    if len(stem.encode("utf-8")) > STEM_MAX:
        raise MwurlError(
            f"{where.value(('mazes',))}: maze file name {stem[:30]}... has {len(stem.encode('utf-8'))} bytes before "
            f"its .txt; at most {STEM_MAX} (it names the maze's figures): rename the file"
        )


def _gym_max_steps(mazes: tuple[Path | GymSource, ...], where: Where) -> int | None:
    """The time limit registered for the config's gym: environments, the default max_steps where they agree."""
    limits = {m.text: time_limit(m, where.value(("mazes",))) for m in mazes if isinstance(m, GymSource)}
    found = {v for v in limits.values() if v is not None}
    if len(found) > 1:
        listed = ", ".join(f"{k} {v}" for k, v in limits.items() if v is not None)
        raise MwurlError(
            f"{where.value(('mazes',))}: the environments' time limits differ ({listed}); set max_steps, the one "
            "horizon of the run"
        )
    return found.pop() if found else None


def _seeds(value: Any, where: Where) -> tuple[int, ...]:
    at = where.value(("seeds",))
    if isinstance(value, bool):
        raise MwurlError(f"{at}: seeds must be a count (5) or a list of seed indices ([0, 3, 7]); got {shown(value)}")
    if isinstance(value, int):
        if not 1 <= value <= SEEDS_MAX:
            raise MwurlError(f"{at}: seeds must be a count from 1 to {SEEDS_MAX}; got {shown(value)}")
        return tuple(range(value))
    if isinstance(value, list) and len(value) > SEEDS_MAX:
        raise MwurlError(f"{at}: seeds lists {len(value)} indices; at most {SEEDS_MAX}")
    if (
        isinstance(value, list)
        and value
        and all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**63 for v in value)
    ):
        if len(set(value)) != len(value):
            raise MwurlError(f"{at}: seeds lists an index twice: {value}")
        return tuple(value)
    raise MwurlError(
        f"{at}: seeds must be a count (5) or a list of distinct seed indices >= 0 ([0, 3, 7]); got {shown(value)}"
    )


def to_plain(obj: Any) -> Any:
    """Parameters as plain YAML data: dataclasses as mappings, strategy weights as a mapping, tuples as lists."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if (
        isinstance(obj, tuple)
        and obj
        and all(isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str) for p in obj)
    ):
        return {k: v for k, v in obj}
    return list(obj) if isinstance(obj, tuple) else obj


def config_to_dict(config: Config) -> dict[str, Any]:
    """The resolved config as plain YAML-ready data; `parse_config` of it gives the same Config."""
    return {
        "name": config.name,
        "mazes": list(config.maze_entries) or [str(p) for p in config.mazes],
        **({"suite": True} if config.suite else {}),
        "dynamics": to_plain(config.dynamics),
        "rewards": to_plain(config.rewards),
        "gamma": config.gamma,
        "episodes": config.episodes,
        "max_steps": config.max_steps,
        # seeds 0 .. N-1 as their count: a study of 100,000 seeds is one line, not 100,000 of them
        "seeds": len(config.seeds) if config.seeds == tuple(range(len(config.seeds))) else list(config.seeds),
        "seed": config.seed,
        "eval_every": {"log": config.eval_every[1]} if isinstance(config.eval_every, tuple) else config.eval_every,
        "methods": {name: to_plain(params) for name, params in config.methods},
        **({"sweep": config.sweep} if config.sweep is not None else {}),
        **({"claims": [dict(c) for c in config.claims]} if config.claims else {}),
    }
