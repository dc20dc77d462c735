"""The method registry: CLI name -> parameter dataclass, builder and summary."""

from __future__ import annotations

from mwurl_cli.methods import q_learning
from mwurl_cli.methods.base import EPISODE_FIELDS, Method, MethodSpec, Setting

REGISTRY: dict[str, MethodSpec] = {spec.name: spec for spec in (q_learning.SPEC,)}

__all__ = ["EPISODE_FIELDS", "REGISTRY", "Method", "MethodSpec", "Setting"]
