"""Shared fixtures: the repository layout and seeded action sequences."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def repo() -> pathlib.Path:
    """The repository root (scenarios/, tests/scenarios/broken/, ...)."""
    return REPO


def seeded_actions(n_actions: int, count: int, seed: int) -> list[int]:
    """``count`` uniform actions from a seeded NumPy generator."""
    return np.random.default_rng(seed).integers(0, n_actions, size=count).tolist()
