"""The method registry: CLI name -> its MethodSpec (parameters, builder, logs, figures, hooks).

Adding a method is one module with its parameters, its class (a `Method`), its kernel and its SPEC, and one line
here; docs/adding-a-method.md walks through it.
"""

from __future__ import annotations

from mwurl_cli.methods import (
    actor_critic,
    grid_experts,
    mirror_descent,
    policy_experts,
    q_learning,
    reward_experts,
    sarsa,
)
from mwurl_cli.methods.base import EPISODE_FIELDS, FigureSpec, Log, Method, MethodSpec, Setting

REGISTRY: dict[str, MethodSpec] = {
    spec.name: spec
    for spec in (
        q_learning.SPEC,
        sarsa.SARSA,
        sarsa.EXPECTED_SARSA,
        actor_critic.SPEC,
        policy_experts.SPEC,
        grid_experts.SPEC,
        reward_experts.SPEC,
        mirror_descent.SPEC,
    )
}


def column_kinds() -> dict[str, dict[str, str]]:
    """Every method log's column kinds by file name (for reading a results folder back)."""
    kinds: dict[str, dict[str, str]] = {}
    for spec in REGISTRY.values():
        for log in spec.logs:
            kinds.setdefault(log.file, {}).update(log.columns)
    return kinds


def spec_of(name: str) -> MethodSpec:
    """The registry entry of a config key: policy-experts@q-star -> policy-experts's."""
    return REGISTRY[name.partition("@")[0]]


__all__ = [
    "EPISODE_FIELDS",
    "REGISTRY",
    "FigureSpec",
    "Log",
    "Method",
    "MethodSpec",
    "Setting",
    "column_kinds",
    "spec_of",
]
