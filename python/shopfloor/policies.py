"""shopfloor's policies from Python: the scripted gate follower, the random baseline and
trained checkpoints, each able to drive a shopfloor env step by step (``act``) or run whole
episodes in Rust (``run_episode``).

>>> env = shopfloor.make("factory")
>>> policy = shopfloor.policies.scripted()
>>> policy.run_episode(env, seed=0)["outcome"]
'success'
"""

from __future__ import annotations

from typing import Any

from . import _native

__all__ = ["Policy", "random", "scripted"]


def native_env(env: Any) -> Any:
    """The ``shopfloor._native.Env`` behind ``env`` (a ``ShopfloorEnv``, a Gymnasium wrapper of
    one, or the native env itself)."""
    if isinstance(env, _native.Env):
        return env
    inner = getattr(getattr(env, "unwrapped", env), "native", None)
    if isinstance(inner, _native.Env):
        return inner
    raise TypeError(f"expected a shopfloor environment, got {type(env).__name__}")


class Policy:
    """A shopfloor policy (wraps ``shopfloor._native.Policy``)."""

    def __init__(self, native: Any):
        self.native = native

    @property
    def name(self) -> str:
        """Name for reports (``scripted``, ``random``, ``checkpoint:late``, ...)."""
        return self.native.name

    def reset(self, env: Any) -> None:
        """Tells the policy a new episode of ``env`` started (call after ``env.reset``)."""
        self.native.reset(native_env(env))

    def act(self, env: Any) -> int:
        """The action for ``env``'s current observation."""
        return self.native.act(native_env(env))

    def run_episode(self, env: Any, seed: int = 0, episode: int = 0, trajectory: bool = False) -> dict[str, Any]:
        """Runs episode ``episode`` of ``seed`` in ``env`` to its end, entirely in Rust; returns the
        summary (``outcome``, ``success``, ``reward``, ``steps``, ``gates_passed``,
        ``path_length``, ``collision``, ``metrics``, and ``trajectory`` when asked for)."""
        return self.native.run_episode(native_env(env), seed, episode, trajectory)

    def __repr__(self) -> str:
        return f"<shopfloor policy {self.name}>"


def scripted() -> Policy:
    """The scripted gate follower: plans through each gate's midpoint with the true pose (the
    reference that shows a scenario is solvable)."""
    return Policy(_native.Policy.scripted())


def random() -> Policy:
    """Uniformly random actions from the episode's ``policy.random`` stream."""
    return Policy(_native.Policy.random())
