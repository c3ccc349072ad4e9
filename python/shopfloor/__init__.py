"""shopfloor from Python: Gymnasium environments of autonomous mobile robots on an industrial
floor, simulated in Rust.

>>> import gymnasium, shopfloor
>>> env = shopfloor.make("corridor")                  # or gymnasium.make("shopfloor/Corridor-v0")
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step(0)
>>> envs = shopfloor.make_vec("factory", num_envs=8)  # stepped in parallel in Rust

See ``docs/python.md`` in the repository for the spaces, the overrides, autoreset and the
figures.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium

from . import _native, policies
from ._native import ScenarioError
from .env import ShopfloorEnv
from .vector import ShopfloorVecEnv

__version__: str = _native.__version__

#: The scenarios shipped inside the native module.
BUNDLED_SCENARIOS: tuple[str, ...] = tuple(_native.bundled_scenarios)

#: Gymnasium ids registered on import, and the bundled scenario each one makes.
ENV_IDS: dict[str, str] = {
    "shopfloor/Factory-v0": "factory",
    "shopfloor/FactoryPeople-v0": "factory_people",
    "shopfloor/Corridor-v0": "corridor",
}

__all__ = [
    "BUNDLED_SCENARIOS",
    "ENV_IDS",
    "ScenarioError",
    "ShopfloorEnv",
    "ShopfloorVecEnv",
    "make",
    "make_vec",
    "policies",
]


def make(scenario: str | os.PathLike = "factory", **overrides: Any) -> ShopfloorEnv:
    """A ``gymnasium.Env`` of ``scenario`` (a file path or a bundled name).

    ``overrides`` change scenario fields by path before the world is built:
    ``make("factory", timing__max_steps=300, safety="oracle")``. A broken scenario or override
    raises ``shopfloor.ScenarioError`` (a ``ValueError``) with the Rust message, which names the
    file, line and column or the field.
    """
    return ShopfloorEnv(scenario, **overrides)


def make_vec(
    scenario: str | os.PathLike = "factory", num_envs: int = 1, *, num_threads: int = 0, **overrides: Any
) -> ShopfloorVecEnv:
    """A ``gymnasium.vector.VectorEnv`` of ``num_envs`` copies of ``scenario``, stepped in parallel
    in Rust on ``num_threads`` threads (0: one per core). Autoreset is ``NEXT_STEP``."""
    return ShopfloorVecEnv(scenario, num_envs, num_threads=num_threads, **overrides)


def _register() -> None:
    for env_id, scenario in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="shopfloor.env:ShopfloorEnv",
            vector_entry_point="shopfloor.vector:ShopfloorVecEnv",
            kwargs={"scenario": scenario},
        )


_register()
