"""``ShopfloorEnv``: one shopfloor world as a ``gymnasium.Env``.

The world is a Rust ``Env`` (bevy_ecs world, rapier physics) built from a scenario with the
standard plugins; ``step`` and ``reset`` release the GIL while Rust runs and return NumPy arrays.
``terminated`` means the task ended (every gate passed, a collision, a missed gate); ``truncated``
means the scenario's episode limit (``timing.max_steps``) was reached. ``info`` carries the
episode outcome (``"success"``, ``"collision_wall"``, ``"miss_outside"``, ``"timeout"``, ...) and
metrics; see :func:`shopfloor.make`.
"""

from __future__ import annotations

import operator
import os
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _native
from ._overrides import overrides_json
from ._spaces import to_gym_space

ObsType = dict[str, np.ndarray]


def action_index(action: Any) -> int:
    """An action as a Python int: ints, NumPy integers and one-element integer arrays."""
    if isinstance(action, np.ndarray):
        if action.size != 1 or action.dtype.kind not in "iu":
            raise ValueError(
                f"an action is one integer, got an array of shape {action.shape} and dtype {action.dtype}"
            )
        return int(action.reshape(()).item())
    if isinstance(action, (bool, np.bool_)):
        raise TypeError("an action is an integer index, got a bool")
    try:
        return operator.index(action)
    except TypeError:
        raise TypeError(
            f"an action is an integer index, got {type(action).__name__} {action!r}"
        ) from None


RENDER_MODES = ("rgb_array",)
RENDER_VIEWS = ("top", "camera")


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` if it is ``None`` or one shopfloor supports, else ``ValueError``."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(
            f"render_mode={render_mode!r} is not supported (supported: None, 'rgb_array'; "
            "shopfloor is headless: film episodes with gymnasium's RecordVideo, or record them "
            "with `shopfloor run --record FILE.rrd`)"
        )
    return render_mode


def check_render_size(render_size: Any) -> tuple[int, int]:
    """``render_size`` as ``(width, height)``, each in ``[1, 4096]``, else ``ValueError``."""
    try:
        width, height = (operator.index(v) for v in render_size)
    except (TypeError, ValueError):
        raise ValueError(f"render_size must be (width, height) in pixels, got {render_size!r}") from None
    for name, v in (("width", width), ("height", height)):
        if not 1 <= v <= 4096:
            raise ValueError(f"render_size {name} must be in [1, 4096], got {v}")
    return width, height


def check_render_view(render_view: Any) -> str:
    """``render_view`` if it is a known view, else ``ValueError``."""
    if render_view not in RENDER_VIEWS:
        raise ValueError(f"render_view={render_view!r} is not known (known: 'top', 'camera')")
    return render_view


class ShopfloorEnv(gymnasium.Env[ObsType, int]):
    """A shopfloor scenario as a Gymnasium environment.

    Args:
        scenario: a scenario file path or a bundled name (``factory``, ``factory_people``,
            ``corridor``).
        render_mode: ``None`` (the default: nothing is drawn) or ``"rgb_array"``: ``render()``
            returns the current frame as a ``(height, width, 3)`` ``uint8`` array, what
            gymnasium's ``RecordVideo`` films.
        render_size: ``(width, height)`` of rendered frames in pixels (default ``(480, 480)``;
            each side in ``[1, 4096]``).
        render_view: ``"top"`` (default: the floor from above, with its solids, the gates (the
            due one marked in magenta), the people and the robot with its heading) or
            ``"camera"`` (the robot camera's colour frame, each pixel repeated by the largest
            whole factor that fits ``render_size``).
        **overrides: scenario fields to change, by path (``timing__max_steps=300``,
            ``safety="oracle"``); see ``docs/python.md``.

    Observation: ``Dict(image=Box(0, 1, (3, 64, 64), float32), vector=Box(low, high, (d,),
    float32))`` (``image`` only when the scenario's observation has one). Action:
    ``Discrete(n)``, the scenario's action table.
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        scenario: str | os.PathLike = "factory",
        render_mode: str | None = None,
        *,
        render_size: tuple[int, int] = (480, 480),
        render_view: str = "top",
        observation_from: str | os.PathLike | None = None,
        **overrides: Any,
    ):
        self.render_mode = check_render_mode(render_mode)
        self.render_size = check_render_size(render_size)
        self.render_view = check_render_view(render_view)
        self.scenario = os.fspath(scenario)
        self.native = _native.Env(
            self.scenario,
            overrides_json(overrides),
            None if observation_from is None else os.fspath(observation_from),
        )
        self.observation_space: spaces.Dict = to_gym_space(self.native.observation_space)
        self.action_space: spaces.Discrete = spaces.Discrete(self.native.n_actions)
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / self.native.control_period)}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsType, dict[str, Any]]:
        """Starts an episode: ``seed`` selects the episode's random streams (episode 0 of that
        seed); without one, the next episode of the current seed (the scenario's seed before
        any). ``options={"episode": k}`` starts episode ``k`` of the seed directly (what replay
        keys name)."""
        if seed is not None:
            seed = operator.index(seed)
            if seed < 0 or seed >= 2**64:
                raise ValueError(f"seed must be in [0, 2**64), got {seed}")
        super().reset(seed=seed)
        episode = None
        if options:
            unknown = sorted(set(options) - {"episode"})
            if unknown:
                raise ValueError(f"unknown reset options {unknown} (known: ['episode'])")
            episode = options.get("episode")
            if episode is not None:
                episode = operator.index(episode)
                if episode < 0:
                    raise ValueError(f"options['episode'] must be >= 0, got {episode}")
        return self.native.reset(seed, episode)

    def step(self, action: Any) -> tuple[ObsType, SupportsFloat, bool, bool, dict[str, Any]]:
        """One control step; ``(observation, reward, terminated, truncated, info)``."""
        a = action_index(action)
        if not -(2**63) <= a < 2**63:
            raise ValueError(f"action {a} is outside the action space Discrete({self.action_space.n})")
        return self.native.step(a)

    def render(self) -> np.ndarray | None:
        """The current frame as a ``(height, width, 3)`` ``uint8`` array with
        ``render_mode="rgb_array"`` (see the class docs for the views); ``None`` without a
        render mode. Rendering never changes the episode."""
        if self.render_mode is None:
            return None
        width, height = self.render_size
        return self.native.render(width, height, self.render_view)

    @property
    def vector_names(self) -> list[str]:
        """Name of each element of the ``vector`` observation."""
        return self.native.vector_names

    @property
    def max_steps(self) -> int:
        """The episode limit in control steps."""
        return self.native.max_steps

    def truth(self) -> dict[str, float]:
        """Ground truth about the robot (``x``, ``y``, ``theta``, ``v``, ``w``, ``next_gate``)."""
        return self.native.truth()

    def __repr__(self) -> str:
        return f"ShopfloorEnv({self.scenario!r})"
