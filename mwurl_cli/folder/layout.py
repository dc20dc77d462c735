"""What a results folder holds, by name: its files, their columns and kinds, and the key that names a row's task."""

from __future__ import annotations

EPISODES_CSV, EVALS_CSV, MANIFEST, SUMMARY_CSV = "episodes.csv", "evals.csv", "manifest.json", "summary.csv"
KEY_COLUMNS = ("method", "maze", "seed", "episode")
EPISODE_COLUMNS = (*KEY_COLUMNS, "return", "discounted_return", "steps", "goal")
#: value, success, gap: of the deployed policy; behaviour_*: of what the method does while it learns (the
#: standard error is empty when the value is exact).
EVAL_COLUMNS = (
    *KEY_COLUMNS,
    "value",
    "success",
    "optimal",
    "gap",
    "stationary",
    "behaviour_value",
    "behaviour_success",
    "behaviour_se",
)
#: The columns every evals.csv of folder format 2 (before the behaviour columns) already had.
EVAL_COLUMNS_2 = EVAL_COLUMNS[:9]
POLICY_COLUMNS = ("state", "row", "col", "value", "up", "right", "down", "left")
#: The final policy of a model that is no grid of four moves (Taxi, say): one row per state.
POLICY_TABLE_CSV = "policy-table.csv"
POLICY_TABLE_COLUMNS = ("state", "label", "value", "action", "probability")
#: The kinds of the columns every results folder has ("int", "float", "text", or "optional": a number that may be
#: empty); a method declares those of its own logs (MethodSpec.logs), and any other column is a float.
KINDS = {
    "point": "int",
    "method": "text",
    "maze": "text",
    "seed": "int",
    "episode": "int",
    "steps": "int",
    "goal": "int",
    "state": "int",
    "row": "int",
    "col": "int",
    "label": "text",
    "action": "text",
    "behaviour_se": "optional",
}
CHECKPOINTS = "checkpoints"
#: A sweep's points, one row each (see `sweep`).
POINTS_CSV = "points.csv"


def key_width(header: str | list[str]) -> int:
    """How many leading columns name a row's task: 4 in a sweep's files (point, method, maze, seed), else 3."""
    first = header[0] if isinstance(header, list) else header.partition(",")[0]
    return 4 if first == "point" else 3


def parse_key(fields: list[str], k: int) -> tuple:
    """A row's task key (as `plan.task_key` makes it) from its first k fields; ValueError if a number is not one."""
    if k == 4:
        return (int(fields[0]), fields[1], fields[2], int(fields[3]))
    return (fields[0], fields[1], int(fields[2]))


def key_label(key: tuple) -> str:
    """A task key as the messages name it (as `plan.Task.label`)."""
    where = f"{key[-3]}/{key[-2]}/seed {key[-1]}"
    return where if len(key) == 3 else f"point {key[0]}/{where}"
