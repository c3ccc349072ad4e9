"""shopfloor from Python: Gymnasium environments of autonomous mobile robots on an industrial
floor, simulated in Rust.

>>> import gymnasium, shopfloor
>>> env = shopfloor.make("corridor")                  # or gymnasium.make("shopfloor/Corridor-v0")
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step(0)
>>> envs = shopfloor.make_vec("factory", num_envs=8)  # stepped in parallel in Rust
>>> policy = shopfloor.policies.load("runs/corridor")  # a trained checkpoint
>>> summary = shopfloor.evaluate("experiments/baselines.ron", jobs=2)

See ``docs/python.md`` in the repository for the spaces, the overrides, autoreset and the
figures.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any

import gymnasium

from . import _native, policies
from ._native import CheckpointError, ExperimentError, ScenarioError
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
    "shopfloor/FactoryLidar-v0": "factory_lidar",
    "shopfloor/Warehouse-v0": "warehouse",
}

__all__ = [
    "BUNDLED_SCENARIOS",
    "ENV_IDS",
    "CheckpointError",
    "ExperimentError",
    "ScenarioError",
    "ShopfloorEnv",
    "ShopfloorVecEnv",
    "evaluate",
    "make",
    "make_vec",
    "policies",
]


def make(scenario: str | os.PathLike = "factory", **overrides: Any) -> ShopfloorEnv:
    """A ``gymnasium.Env`` of ``scenario`` (a file path or a bundled name).

    ``overrides`` change scenario fields by path before the world is built:
    ``make("factory", timing__max_steps=300, safety="oracle")``. ``observation_from=PATH`` (a
    checkpoint) gives a scenario that sets no ``observation`` section the one that checkpoint
    was trained with, as ``shopfloor run --policy checkpoint:PATH`` does:
    ``make("factory", observation_from="assets/policy_general.safetensors")``. A broken scenario or override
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


def evaluate(
    experiment: str | os.PathLike,
    jobs: int | None = None,
    out: str | os.PathLike | None = None,
    *,
    resume: bool = False,
    plots: bool = False,
) -> dict[str, Any]:
    """Runs every arm x seed episode of an experiment file (``experiments/*.ron``, see
    ``docs/eval.md``) in Rust on ``jobs`` threads (default: one per core) and returns the summary,
    the same dict as the ``summary.json`` written (``experiment``, ``episodes``, ``failures``,
    ``arms`` with rates and means and their 95% intervals, ``comparisons``).

    ``out`` is the results folder (``episodes.csv``, ``summary.json``, ``summary.md``,
    ``failures.csv``; the PNGs too with ``plots``); without it the results go to a temporary
    folder that is removed afterwards. ``resume`` continues the results already in ``out``. The
    numbers depend only on the experiment, never on ``jobs``. A broken experiment raises
    ``shopfloor.ExperimentError`` (a ``ValueError``) naming the file, line and column or field.
    """
    if jobs is None:
        jobs = os.cpu_count() or 1
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    if out is not None:
        return _native.evaluate(os.fspath(experiment), os.fspath(out), jobs, resume, plots)
    if resume:
        raise ValueError("resume=True needs the results folder `out` to continue")
    with tempfile.TemporaryDirectory(prefix="shopfloor-eval-") as tmp:
        return _native.evaluate(os.fspath(experiment), os.path.join(tmp, "results"), jobs, False, plots)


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
