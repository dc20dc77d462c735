"""The method registry: CLI name -> parameter dataclass, builder and summary."""

from __future__ import annotations

from mwurl_cli.methods import actor_critic, grid_experts, policy_experts, q_learning, reward_experts
from mwurl_cli.methods.base import EPISODE_FIELDS, Method, MethodSpec, Setting

REGISTRY: dict[str, MethodSpec] = {
    spec.name: spec
    for spec in (q_learning.SPEC, actor_critic.SPEC, policy_experts.SPEC, grid_experts.SPEC, reward_experts.SPEC)
}

__all__ = ["EPISODE_FIELDS", "REGISTRY", "Method", "MethodSpec", "Setting"]
