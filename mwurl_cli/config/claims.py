"""A config's `claims:` block: the published results a run reproduces, each with its measure, its source and the
rule it is held to; checked here, measured by `analysis.reproductions` and printed by `mwurl compare`.

    claims:
      - what: "Q-learning's online return, episodes 100-500"
        source: "Sutton & Barto (2018), Figure 6.4"
        method: q-learning
        measure: online_return          # online_return | episodes_within | value | rows_above
        episodes: [100, 500]            # online_return: the episodes averaged, first .. last - 1
        published: -50
        tolerance: {se: 3, read: 2.5}   # or {sd: 3, read: 5} (the source is one run), or {exact: 0.5}
      - what: "Expected Sarsa above Sarsa at alpha {alpha}"
        each: {alpha: [0.1, 0.5]}       # one claim per value, {alpha} filled in
        method: expected-sarsa
        at: {alpha: "{alpha}"}          # a sweep's point: the one whose methods.METHOD.alpha is that value
        measure: online_return
        episodes: [0, 100]
        than: {method: sarsa, at: {alpha: "{alpha}"}}   # an ordering: above `than` (holds: above) or alike (same)
        holds: above
        tolerance: {se: 3}
"""

from __future__ import annotations

import itertools
import math
from typing import Any

from mwurl_cli.errors import MwurlError

MEASURES = {
    "online_return": "each seed's mean return (the maze's reward, while it learns) over `episodes: [first, last]`",
    "episodes_within": "each seed's count of episodes completed within its first `steps` time steps",
    "value": "the exact value from the start at the last evaluation point, `of` the deployed policy (each seed), "
    "the optimum or the uniform random policy",
    "rows_above": "the rows of a method's log `file` whose `column` is above its `bound` column (all seeds)",
}
KEYS = {
    "what", "source", "method", "maze", "at", "each", "measure", "episodes", "steps", "of", "file", "column",
    "bound", "published", "than", "holds", "tolerance",
}  # fmt: skip
TOLERANCES = ("se", "sd", "exact", "read")
#: The claims a config may state (after `each` is expanded).
CLAIMS_MAX = 1000


def check_claims(
    raw: Any, at: str, methods: tuple[str, ...], mazes: tuple[str, ...], swept: set[str], strict: bool = True
) -> tuple:
    """The claims block as a tuple of checked claims (plain mappings, `each` expanded); `at` is where the block is
    (file:line:col), `methods` and `mazes` the config's names, `swept` its sweep's keys (dotted). Not `strict` (a
    results folder's own config): a claim may name a method the run left out (`--method`), as it was checked when
    the run started; the report notes it as not in the folder."""
    if not isinstance(raw, list) or not all(isinstance(c, dict) for c in raw):
        raise MwurlError(f"{at}: claims must be a list of claims, each a mapping (see mwurl config)")
    out = []
    for i, claim in enumerate(raw):
        for one in _expanded(claim, f"{at}: claims[{i}]"):
            out.append(_checked(one, f"{at}: claims[{i}]", methods, mazes, swept, strict))
            if len(out) > CLAIMS_MAX:
                raise MwurlError(f"{at}: more than {CLAIMS_MAX} claims")
    return tuple(out)


def _expanded(claim: dict, where: str) -> list[dict]:
    """A claim once per combination of its `each` values, each `{name}` in its text fields filled in."""
    each = claim.get("each", {})
    if not isinstance(each, dict) or not all(isinstance(v, list) and v for v in each.values()):
        raise MwurlError(f"{where}: each must map names to lists of values, such as {{alpha: [0.1, 0.5]}}")
    out = []
    for values in itertools.product(*each.values()):
        names = dict(zip(map(str, each), values, strict=True))
        out.append({k: _filled(v, names, where) for k, v in claim.items() if k != "each"})
    return out


def _filled(value: Any, names: dict[str, Any], where: str) -> Any:
    if isinstance(value, dict):
        return {k: _filled(v, names, where) for k, v in value.items()}
    if isinstance(value, list):
        return [_filled(v, names, where) for v in value]
    if not isinstance(value, str) or "{" not in value:
        return value
    whole = value.strip()
    if whole.startswith("{") and whole.endswith("}") and whole[1:-1] in names:
        return names[whole[1:-1]]  # a value of its own (a number stays a number)
    try:
        return value.format(**names)
    except (KeyError, IndexError, ValueError) as e:
        raise MwurlError(f"{where}: {value!r} names {e} that `each` does not give") from None


def _checked(
    c: dict, where: str, methods: tuple[str, ...], mazes: tuple[str, ...], swept: set[str], strict: bool = True
) -> dict:
    unknown = sorted(set(map(str, c)) - KEYS)
    if unknown:
        raise MwurlError(f"{where}: unknown key {unknown[0]!r} (valid: {', '.join(sorted(KEYS))})")
    for key in ("what", "source", "method", "measure"):
        if not isinstance(c.get(key), str) or not c[key].strip():
            raise MwurlError(f"{where}: {key} must be text (what the claim says, where it is published, ...)")
    if c["measure"] not in MEASURES:
        raise MwurlError(f"{where}: measure {c['measure']!r} is not one of {', '.join(MEASURES)}")
    if strict:
        _target(c, where, methods, mazes, swept)
    if "than" in c:
        if not isinstance(c["than"], dict) or set(c["than"]) - {"method", "at", "maze"}:
            raise MwurlError(f"{where}: than must be {{method: NAME, at: {{...}}}}, the measure it is compared with")
        if strict:
            _target({"maze": c.get("maze"), **c["than"]}, f"{where}: than", methods, mazes, swept)
        if c.get("holds", "above") not in ("above", "same") or "published" in c:
            raise MwurlError(f"{where}: an ordering (than) holds above or same, and has no published number")
    elif not _number(c.get("published")):
        raise MwurlError(f"{where}: published must be the published number (or give than: for an ordering)")
    _measure_keys(c, where)
    _tolerance(c.get("tolerance", {"se": 3}), where, ordering="than" in c)
    return {**c, "maze": c.get("maze") or (mazes[0] if len(mazes) == 1 else None)}


def _target(c: dict, where: str, methods: tuple[str, ...], mazes: tuple[str, ...], swept: set[str]) -> None:
    if c.get("method") not in methods:
        raise MwurlError(f"{where}: method {c.get('method')!r} is not one of the config's ({', '.join(methods)})")
    maze = c.get("maze")
    if maze is None and len(mazes) > 1:
        raise MwurlError(f"{where}: the config has {len(mazes)} mazes: name the claim's maze ({', '.join(mazes)})")
    if maze is not None and maze not in mazes:
        raise MwurlError(f"{where}: maze {maze!r} is not one of the config's ({', '.join(mazes)})")
    point = c.get("at", {})
    if not isinstance(point, dict):
        raise MwurlError(f"{where}: at must map a swept key to its value, such as {{alpha: 0.5}}")
    for key in point:
        if f"methods.{c['method']}.{key}" not in swept and str(key) not in swept:
            raise MwurlError(f"{where}: at: {key} is not a swept key of {c['method']} (swept: {', '.join(swept)})")


def _measure_keys(c: dict, where: str) -> None:
    measure = c["measure"]
    if measure == "online_return":
        eps = c.get("episodes")
        if not (isinstance(eps, list) and len(eps) == 2 and all(map(_count, eps)) and eps[0] < eps[1]):
            raise MwurlError(f"{where}: online_return needs episodes: [first, last] with 0 <= first < last")
    if measure == "episodes_within" and not (_count(c.get("steps")) and c["steps"] > 0):
        raise MwurlError(f"{where}: episodes_within needs steps: the time steps counted (an integer >= 1)")
    if measure == "value" and c.get("of", "deployed") not in ("deployed", "optimal", "uniform"):
        raise MwurlError(f"{where}: value is `of` deployed, optimal or uniform, not {c.get('of')!r}")
    if measure == "rows_above" and not all(isinstance(c.get(k), str) for k in ("file", "column", "bound")):
        raise MwurlError(f"{where}: rows_above needs file, column and bound (a method's log and two of its columns)")


def _tolerance(t: Any, where: str, ordering: bool) -> None:
    spread = [k for k in ("se", "sd", "exact") if isinstance(t, dict) and k in t]
    if (
        not isinstance(t, dict)
        or set(t) - set(TOLERANCES)
        or len(spread) != 1
        or not all(_number(v) and v >= 0 for v in t.values())
        or (ordering and set(t) != {"se"})
    ):
        what = "{se: k}" if ordering else "{se: k, read: r}, {sd: k, read: r} or {exact: r}"
        raise MwurlError(f"{where}: tolerance must be {what} (numbers >= 0)")


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _count(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and x >= 0
