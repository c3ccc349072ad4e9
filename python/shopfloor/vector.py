"""``ShopfloorVecEnv``: many shopfloor worlds as one ``gymnasium.vector.VectorEnv``, stepped in
parallel in Rust (a rayon pool, GIL released) and returned as batched NumPy arrays, with no
per-environment Python in the loop.

Autoreset is Gymnasium's ``NEXT_STEP`` mode (the default of ``SyncVectorEnv`` and
``AsyncVectorEnv``): the step that ends a sub-environment's episode returns its last
observation with ``terminated`` or ``truncated`` set; on the next ``step`` that sub-environment
ignores its action, starts the next episode of its seed and returns the reset observation with
reward 0 and both flags false.
"""

from __future__ import annotations

import operator
import os
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from . import _native
from ._overrides import overrides_json
from .env import check_render_mode, check_render_size, check_render_view
from ._spaces import to_gym_space

try:  # Gymnasium >= 1.1 names the autoreset modes.
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP: Any = AutoresetMode.NEXT_STEP
except ImportError:  # pragma: no cover - Gymnasium 1.0 has only this mode
    _NEXT_STEP = "NextStep"


def _seed(value: Any, what: str) -> int:
    seed = operator.index(value)
    if seed < 0 or seed >= 2**64:
        raise ValueError(f"{what} must be in [0, 2**64), got {seed}")
    return seed


#: Most sub-environments one vector env holds (``_native.VecEnv`` has the same limit).
MAX_NUM_ENVS = 4096
#: Most threads a vector env starts.
MAX_NUM_THREADS = 1024


class ShopfloorVecEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` copies of a scenario stepped in parallel in Rust.

    Args:
        scenario: a scenario file path or a bundled name.
        num_envs: number of sub-environments.
        num_threads: threads stepping them (0: one per core).
        render_mode, render_size, render_view: as for :class:`shopfloor.ShopfloorEnv`;
            ``render()`` gives one frame per sub-environment.
        **overrides: scenario fields to change, as for :func:`shopfloor.make`.

    ``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i``; a list gives each its own seed
    (``None`` entries start their next episode). Without a seed, the first reset uses the
    scenario's seed plus ``i`` and later ones start each sub-environment's next episode.
    ``options={"reset_mask": mask}`` resets only where ``mask`` is true.

    ``info`` holds arrays over the sub-environments with Gymnasium's ``_key`` masks: ``step``,
    ``gates_passed``, ``path_length``, ``episode_reward``, ``episode_seed``, ``episode_index``,
    and, for
    sub-environments whose episode just ended, ``outcome`` and ``is_success``.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": _NEXT_STEP}

    def __init__(
        self,
        scenario: str | os.PathLike = "factory",
        num_envs: int = 1,
        *,
        num_threads: int = 0,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 480),
        render_view: str = "top",
        observation_from: str | os.PathLike | None = None,
        **overrides: Any,
    ):
        self.render_mode = check_render_mode(render_mode)
        self.render_size = check_render_size(render_size)
        self.render_view = check_render_view(render_view)
        num_envs = operator.index(num_envs)
        num_threads = operator.index(num_threads)
        if not 1 <= num_envs <= MAX_NUM_ENVS:
            raise ValueError(f"num_envs must be at least 1 and at most {MAX_NUM_ENVS}, got {num_envs}")
        if not 0 <= num_threads <= MAX_NUM_THREADS:
            raise ValueError(f"num_threads must be >= 0 (0: one per core) and <= {MAX_NUM_THREADS}, got {num_threads}")
        self.scenario = os.fspath(scenario)
        self.native = _native.VecEnv(
            self.scenario,
            num_envs,
            overrides_json(overrides),
            num_threads,
            None if observation_from is None else os.fspath(observation_from),
        )
        self.num_envs = num_envs
        self.single_observation_space: spaces.Dict = to_gym_space(self.native.observation_space)
        self.single_action_space: spaces.Discrete = spaces.Discrete(self.native.n_actions)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = dict(type(self).metadata)

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Resets the sub-environments; returns the batched ``(observation, info)``."""
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed list has {len(seed)} entries, the vector env has {self.num_envs}")
            seeds = [None if s is None else _seed(s, "seed") for s in seed]
            super().reset(seed=None)
        elif seed is not None:
            base = _seed(seed, "seed")
            seeds = [base + i for i in range(self.num_envs)]
            _seed(seeds[-1], f"seed + {self.num_envs - 1}")
            super().reset(seed=base)
        else:
            seeds = None
        mask = None
        if options:
            unknown = sorted(set(options) - {"reset_mask"})
            if unknown:
                raise ValueError(f"unknown reset options {unknown} (known: ['reset_mask'])")
            if options.get("reset_mask") is not None:
                m = np.asarray(options["reset_mask"])
                if m.dtype != np.bool_ or m.shape != (self.num_envs,):
                    raise ValueError(
                        f"reset_mask must be a bool array of shape ({self.num_envs},), got {m.dtype} {m.shape}"
                    )
                mask = m.tolist()
        return self.native.reset(seeds, mask)

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every sub-environment; ``actions`` holds one integer per sub-environment."""
        a = np.asarray(actions)
        if a.dtype.kind not in "iu":
            raise ValueError(f"actions must be integers, got dtype {a.dtype}")
        if a.shape != (self.num_envs,):
            raise ValueError(f"expected actions of shape ({self.num_envs},), got {a.shape}")
        if a.dtype != np.int64:
            if a.dtype == np.uint64 and a.size and int(a.max()) >= 2**63:
                raise ValueError(
                    f"action {int(a.max())} is outside the action space Discrete({self.single_action_space.n})"
                )
            a = a.astype(np.int64)
        return self.native.step(np.ascontiguousarray(a))

    @property
    def num_threads(self) -> int:
        """Threads in the Rust stepping pool."""
        return self.native.num_threads

    def render(self) -> tuple[np.ndarray, ...] | None:
        """With ``render_mode="rgb_array"``, one ``(height, width, 3)`` ``uint8`` frame per
        sub-environment (as :meth:`ShopfloorEnv.render` draws it); ``None`` without."""
        if self.render_mode is None:
            return None
        width, height = self.render_size
        return tuple(self.native.render(i, width, height, self.render_view) for i in range(self.num_envs))

    def __repr__(self) -> str:
        return f"ShopfloorVecEnv({self.scenario!r}, num_envs={self.num_envs})"
