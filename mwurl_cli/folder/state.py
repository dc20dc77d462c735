"""A method's whole state as bytes, and back: what lets a run resume exactly where it stopped.

The state is the method object's attributes (tables, log-weights, generator states, round counters, an inner learner
and its rater), pickled with the model and any attribute the method names in ``derived`` (rebuilt identically from
the config, such as policy-experts' table of all policies) replaced by references.
"""

from __future__ import annotations

import io
import pickle
from typing import Any

from mwurl_cli.model.mdp import TabularMDP


def save_state(method: Any, mdp: TabularMDP) -> bytes:
    """Pickle method.__dict__ without the model or the derived attributes."""
    shared = {
        id(mdp): "mdp",
        **{id(getattr(method, n)): n for n in method.derived if hasattr(method, n)},
    }

    class _Pickler(pickle.Pickler):
        def persistent_id(self, obj: Any) -> str | None:
            return shared.get(id(obj))

    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(vars(method))
    return buf.getvalue()


def restore_state(method: Any, mdp: TabularMDP, data: bytes) -> None:
    """Put a saved state into a freshly built method of the same config, task and model."""
    lookup = {"mdp": mdp, **{n: getattr(method, n) for n in method.derived if hasattr(method, n)}}

    class _Unpickler(pickle.Unpickler):
        def persistent_load(self, pid: str) -> Any:
            return lookup[pid]

    vars(method).update(_Unpickler(io.BytesIO(data)).load())
