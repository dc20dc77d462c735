"""Parameter fields with a one-line doc and a check; the schema of every config section and method; how a value is
read from YAML."""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import typing
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import yaml


@dataclass(frozen=True)
class Check:
    """A constraint on one value: an optional interval, or a set of choices. Its kind (float, int, str, bool, a list
    of them, a mapping of names to numbers) and whether it may be null come from the field's annotation (see
    `checks_of`); `kind` is given only where no annotation says it: "schedule" (every k episodes, or {log: N}) and
    "section" (the parameters of the method a sibling field names)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    kind: str = ""  # "float", "int", "str", "bool", "floats", "ints", "weights", "schedule", "section"
    nullable: bool = False
    section_of: str = ""  # kind "section": the sibling field naming the method whose parameters this holds
    path: bool = False  # a file name: resolved like a maze (working directory, then the config's folder), kept absolute

    def describe(self) -> str:
        """The accepted values, as a phrase for messages and `mwurl methods`."""
        if self.kind == "weights":
            text = f"a mapping of {' | '.join(self.choices)} to numbers"
        elif self.kind == "schedule":
            text = "an integer in [1, inf), or {log: N} (about N points spread logarithmically, N in [2, 10000])"
        elif self.choices:
            text = " | ".join(self.choices)
        elif self.lo is not None or self.hi is not None:
            left = "(" if self.lo_open else "["
            right = ")" if self.hi_open or self.hi is None else "]"
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            what = {"int": "an integer", "ints": "a list of integers", "floats": "a list of numbers"}
            text = f"{what.get(self.kind, 'a number')} in {left}{lo}, {hi}{right}"
        else:
            text = {
                "float": "a number",
                "int": "an integer",
                "str": "text",
                "bool": "true or false",
                "floats": "a list of numbers",
                "ints": "a list of integers",
                "section": f"the parameters of the {self.section_of}",
            }[self.kind]
        return text + (" or null" if self.nullable else "")


def param(default: Any, doc: str, check: Check = Check()) -> Any:
    """A dataclass field carrying its doc and check, for config validation and `mwurl methods`."""
    return dataclasses.field(default=default, metadata={"doc": doc, "check": check})


def prob(default: Any, doc: str, *, hi_open: bool = False) -> Any:
    """A field holding a probability in [0, 1] (or [0, 1)); fractions such as 2/3 are accepted."""
    return param(default, doc, Check(0.0, 1.0, hi_open=hi_open))


#: A field's annotation -> its kind (a `| None` in it makes the value nullable).
KINDS = {
    float: "float",
    int: "int",
    str: "str",
    bool: "bool",
    tuple[float, ...]: "floats",
    tuple[int, ...]: "ints",
    tuple[tuple[str, float], ...]: "weights",
}


@functools.cache
def checks_of(cls: type) -> dict[str, Check]:
    """Every documented field's check, its kind and nullability from the field's annotation (a field whose check
    names its kind keeps it)."""
    hints = typing.get_type_hints(cls)
    out = {}
    for name, f in fields_of(cls).items():
        check, hint = f.metadata["check"], hints[name]
        args = typing.get_args(hint)
        nullable = type(None) in args and hint is not Any
        bare = next((a for a in args if a is not type(None)), hint) if nullable else hint
        kind = check.kind or KINDS.get(bare)
        if kind is None:
            raise TypeError(f"{cls.__name__}.{name}: no kind for the annotation {hint!r}; give Check(kind=...)")
        out[name] = dataclasses.replace(check, kind=kind, nullable=nullable or check.nullable)
    return out


def coerce(value: Any, check: Check) -> tuple[Any, str | None]:
    """Convert `value` to the checked kind (see `checks_of`); returns (value, None) or (None, why it is not
    accepted)."""
    if value is None:
        return (None, None) if check.nullable else (None, f"must be {check.describe()}, not null")
    return CONVERTERS[check.kind](value, check)


def _items(value: Any, check: Check) -> tuple[Any, str | None]:
    """A list of numbers ("floats") or integers ("ints"), each checked as one."""
    if not isinstance(value, list):
        return None, f"must be {check.describe()}; got {shown(value)}"
    out = []
    for item in value:
        one, why = coerce(item, dataclasses.replace(check, kind=check.kind[:-1], nullable=False))
        if why:
            return None, f"item {item!r} {why}"
        out.append(one)
    return tuple(out), None


def _weights(value: Any, check: Check) -> tuple[Any, str | None]:
    """A mapping of names (the check's choices) to numbers, kept as ((name, number), ...)."""
    pairs = list(value.items()) if isinstance(value, dict) else value
    if not isinstance(pairs, list) or not pairs or not all(isinstance(p, (list, tuple)) and len(p) == 2 for p in pairs):
        return None, f"must be {check.describe()}, such as {{{check.choices[0]}: 1.0}}; got {shown(value)}"
    out = []
    for key, number in pairs:
        if key not in check.choices:
            return None, f"names unknown strategy {key!r} (valid: {', '.join(check.choices)})"
        one, why = coerce(number, Check(kind="float"))
        if why:
            return None, f"scale of {key!r} {why}"
        out.append((key, one))
    return tuple(out), None


def _schedule(value: Any, check: Check) -> tuple[Any, str | None]:
    """Every k episodes (an integer k >= 1), or {log: N}: kept as ("log", N)."""
    if isinstance(value, dict):
        if set(value) != {"log"}:
            return None, f"must be {check.describe()}; got {shown(value)}"
        n, why = coerce(value["log"], Check(2, 10_000, kind="int"))
        return (None, f"log {why}") if why else (("log", n), None)
    return coerce(value, Check(1, None, kind="int"))


def _bool(value: Any, check: Check) -> tuple[Any, str | None]:
    return (value, None) if isinstance(value, bool) else (None, f"must be true or false; got {shown(value)}")


def _str(value: Any, check: Check) -> tuple[Any, str | None]:
    if not isinstance(value, str) or (check.choices and value not in check.choices):
        return None, f"must be one of {check.describe()}; got {shown(value)}"
    return str(value), None


def _numeric(value: Any, check: Check) -> tuple[Any, str | None]:
    """A float or an int (kind "int": a whole number) within the check's interval."""
    number = _number(value)
    if number is _TOO_LARGE:
        return None, f"must be {check.describe()}; got {shown(value)}, too large for a number"
    if number is None or isinstance(value, bool):
        return None, f"must be {check.describe()}; got {shown(value)}{_quoted(value)}"
    if check.kind == "int":
        if number != int(number):
            return None, f"must be {check.describe()}; got {shown(value)}"
        number = int(number)
    if not math.isfinite(number):
        return None, f"must be {check.describe()}; got {shown(value)}"
    if check.lo is not None and (number < check.lo or (check.lo_open and number == check.lo)):
        return None, f"must be {check.describe()}; got {shown(value)}"
    if check.hi is not None and (number > check.hi or (check.hi_open and number == check.hi)):
        return None, f"must be {check.describe()}; got {shown(value)}"
    return number, None


#: How a value of each kind is read (see `coerce`).
CONVERTERS = {
    "float": _numeric,
    "int": _numeric,
    "str": _str,
    "bool": _bool,
    "floats": _items,
    "ints": _items,
    "weights": _weights,
    "schedule": _schedule,
}


#: What `_number` returns for a number beyond a float's range (1e400, a 400-digit integer).
_TOO_LARGE: Any = object()


def _number(value: Any) -> Any:
    """A float from an int, a float, or plain text YAML leaves as text ('2/3', '1e3'); None when it is not a number
    (quoted digits, "1.0", are text: see `Quoted`), `_TOO_LARGE` (an infinity that is not one) when it is beyond a
    float's range."""
    try:
        if isinstance(value, (int, float)):
            return float(value)
        if isinstance(value, str) and not isinstance(value, Quoted):
            return float(Fraction(value.strip()))
    except (ValueError, ZeroDivisionError):
        return None
    except OverflowError:
        return _TOO_LARGE
    return None


def _quoted(value: Any) -> str:
    """The hint for a number written in quotes ("1.0")."""
    return ", in quotes: write the number without them" if isinstance(value, Quoted) else ""


class Quoted(str):
    """Text that was quoted in the YAML and reads as a number ("1.0"): text the user meant as text, or a quoting
    slip, so it is refused where a number is asked for, not guessed (a plain 2/3 or 1e3 stays a number)."""


def _scalar(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> str:
    value = loader.construct_scalar(node)
    if node.style in ("'", '"') and value.strip():
        try:
            float(value)
        except ValueError:
            return value
        return Quoted(value)
    return value


#: PyYAML's safe loader, in C (libyaml) where PyYAML was built with it: a folder's config.yaml of 10,000 seeds reads
#: in 0.2 s instead of 2 s. Both give the same data and marks; libyaml refuses nesting past 1,000 levels itself.
SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class Loader(SafeLoader):
    """YAML as a config is read: PyYAML's safe loader with YAML 1.2's booleans (true and false only), so that `yes`,
    `no`, `on` and `off` are text, refused where a boolean is asked for, as `1` is, instead of silently true."""


Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
Loader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)


Loader.add_constructor("tag:yaml.org,2002:str", _scalar)
yaml.add_representer(Quoted, yaml.SafeDumper.represent_str, Dumper=yaml.SafeDumper)  # written as the text it is


def load_plain(text: str) -> Any:
    """YAML that mwurl wrote (a folder's config.yaml, a sweep's points) as plain data, by the safe loader."""
    return yaml.load(text, Loader=SafeLoader)  # noqa: S506 - SafeLoader is PyYAML's safe loader


def load_yaml(text: str) -> Any:
    """YAML text as plain data, read by `Loader`."""
    return yaml.load(text, Loader=Loader)  # noqa: S506 - Loader is a SafeLoader


def shown(value: Any) -> str:
    """A value in a message, cut short where it is long (a 400-digit integer, a mapping of a thousand keys)."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"


def fields_of(cls: type) -> dict[str, dataclasses.Field]:
    """The documented fields of a parameter dataclass, by name."""
    return {f.name: f for f in dataclasses.fields(cls) if "check" in f.metadata}
