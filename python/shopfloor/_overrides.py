"""Keyword overrides of a scenario, as the JSON text the native module applies.

``make("factory", timing__max_steps=300)``, ``make("factory", **{"timing.max_steps": 300})`` and
``make("factory", timing={"max_steps": 300})`` all set ``timing.max_steps``; ``safety`` also takes
a string: ``"off"``, ``"oracle"``, ``"detector:PATH"`` or the path of a detector checkpoint.
"""

from __future__ import annotations

import json
import os
from typing import Any, Mapping

import numpy as np

_SAFETY_MODES = {"off": "Off", "oracle": "Oracle"}


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"override value {value!r} of type {type(value).__name__} is not JSON data")


def _safety(value: Any) -> Any:
    """``safety="oracle"`` and friends as the scenario's ``safety`` section."""
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if isinstance(value, str):
        mode = _SAFETY_MODES.get(value.lower())
        if mode is not None:
            return {"mode": mode}
        path = value[len("detector:") :] if value.startswith("detector:") else value
        if not path:
            raise ValueError('safety="detector:PATH" needs the path of a detector checkpoint')
        return {"mode": {"Detector": path}}
    return value


def overrides_json(overrides: Mapping[str, Any]) -> str | None:
    """The overrides as JSON text, or ``None`` when there are none."""
    if not overrides:
        return None
    patched = dict(overrides)
    if "safety" in patched:
        patched["safety"] = _safety(patched["safety"])
    try:
        return json.dumps(patched, default=_plain, allow_nan=False)
    except ValueError as e:  # NaN or infinity
        raise ValueError(f"overrides must be finite numbers: {e}") from None
