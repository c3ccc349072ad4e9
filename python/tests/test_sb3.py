"""Stable-Baselines3 trains on a shopfloor env: SB3's own env checker passes, and DQN with a
MultiInputPolicy (the Dict observation) runs a few thousand steps, finishing episodes."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import shopfloor

sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")


def test_sb3_env_checker_passes():
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(shopfloor.make("corridor"), warn=True)
    assert [str(w.message) for w in caught] == []


def test_dqn_multi_input_policy_trains_on_the_corridor():
    torch.set_num_threads(1)
    env = shopfloor.make("corridor")
    model = sb3.DQN(
        "MultiInputPolicy",
        env,
        learning_starts=500,
        buffer_size=10_000,
        batch_size=32,
        train_freq=4,
        target_update_interval=500,
        exploration_fraction=0.5,
        policy_kwargs={"net_arch": [64, 64]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=3000)
    assert model.num_timesteps == 3000
    # SB3's Monitor saw whole episodes end (the corridor's limit is 200 steps).
    assert len(model.ep_info_buffer) >= 15
    assert all(np.isfinite(ep["r"]) for ep in model.ep_info_buffer)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert 0 <= int(action) < env.action_space.n
    env.step(action)
