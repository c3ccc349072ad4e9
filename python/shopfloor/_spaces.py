"""Gymnasium spaces from the plain-data spaces the native module describes."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces


def to_gym_space(desc: dict[str, Any]) -> spaces.Space:
    """Turns ``{"type": "discrete" | "box" | "dict", ...}`` into the matching Gymnasium space."""
    kind = desc["type"]
    if kind == "discrete":
        return spaces.Discrete(int(desc["n"]))
    if kind == "box":
        low = np.asarray(desc["low"], dtype=np.float32)
        high = np.asarray(desc["high"], dtype=np.float32)
        return spaces.Box(low=low, high=high, shape=tuple(desc["shape"]), dtype=np.float32)
    if kind == "dict":
        return spaces.Dict({name: to_gym_space(sub) for name, sub in desc["spaces"]})
    raise ValueError(f"unknown space type {kind!r}")
