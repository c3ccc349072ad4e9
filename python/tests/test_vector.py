"""The native vector env: batched spaces and arrays, NEXT_STEP autoreset identical to
Gymnasium's SyncVectorEnv over the single env, seeding, reset masks and thread-count
independence."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

import shopfloor
from conftest import seeded_actions

SHORT = {"timing__max_steps": 9}


def rollout(envs, actions, seed):
    obs, _ = envs.reset(seed=seed)
    trace = [(obs["vector"].copy(), None, None, None)]
    for a in actions:
        obs, r, te, tr, _ = envs.step(a)
        trace.append((obs["vector"].copy(), np.asarray(r, dtype=np.float64), te.copy(), tr.copy()))
    return trace


def assert_same(a, b):
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b)):
        for i, (u, v) in enumerate(zip(x, y)):
            if u is None:
                assert v is None
            else:
                np.testing.assert_array_equal(u, v, err_msg=f"step {k}, field {i}")


def test_spaces_are_batched():
    envs = shopfloor.make_vec("factory", 4)
    single = shopfloor.make("factory")
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.action_space == spaces.MultiDiscrete([single.action_space.n] * 4)
    assert envs.observation_space["vector"].shape == (4,) + single.observation_space["vector"].shape
    obs, info = envs.reset(seed=0)
    assert obs in envs.observation_space
    assert obs["vector"].dtype == np.float32 and obs["vector"].flags["C_CONTIGUOUS"]
    obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert obs in envs.observation_space
    assert rewards.shape == (4,) and rewards.dtype == np.float64
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    for key in ("step", "gates_passed", "path_length", "episode_reward", "episode_seed", "episode_index"):
        assert info[key].shape == (4,) and info[f"_{key}"].all(), key
    np.testing.assert_array_equal(info["episode_seed"], [0, 1, 2, 3])


@pytest.mark.parametrize("name", ["corridor", "factory_people"])
def test_matches_sync_vector_env_through_autoresets(name):
    n = 3
    native = shopfloor.make_vec(name, n, **SHORT)
    sync = gymnasium.vector.SyncVectorEnv([lambda: shopfloor.make(name, **SHORT) for _ in range(n)])
    actions = np.array(seeded_actions(3, 30 * n, seed=2)).reshape(30, n)
    a = rollout(native, actions, seed=20)
    b = rollout(sync, actions, seed=20)
    assert_same(a, b)
    # Episodes of 9 steps over 30 steps: every sub-environment autoreset at least twice.
    assert sum(bool(t[3].any()) for t in a[1:]) >= 3


def test_matches_sync_vector_env_through_collisions():
    # Driving straight ahead ends corridor episodes by collisions and gate passes or misses:
    # their infos (with a `collision` entry in some sub-environments only) batch in both.
    n = 4
    native = shopfloor.make_vec("corridor", n)
    sync = gymnasium.vector.SyncVectorEnv([lambda: shopfloor.make("corridor") for _ in range(n)])
    actions = np.zeros((150, n), dtype=np.int64)
    a = rollout(native, actions, seed=0)
    b = rollout(sync, actions, seed=0)
    assert_same(a, b)
    assert sum(int(t[2].sum()) for t in a[1:]) >= 2 * n


def test_next_step_autoreset_semantics():
    n = 4
    envs = shopfloor.make_vec("corridor", n, **SHORT)
    single = shopfloor.make("corridor", **SHORT)
    envs.reset(seed=1)
    actions = np.array(seeded_actions(3, 25 * n, seed=4)).reshape(25, n)
    ended = np.zeros(n, dtype=bool)
    episodes = np.zeros(n, dtype=np.int64)
    autoresets = 0
    for a in actions:
        obs, rewards, terminated, truncated, info = envs.step(a)
        for i in np.flatnonzero(ended):
            # The step after an episode's end is its reset: action ignored, reward 0, no flags,
            # the next episode of the sub-environment's seed.
            autoresets += 1
            episodes[i] += 1
            assert rewards[i] == 0.0 and not terminated[i] and not truncated[i]
            assert info["step"][i] == 0 and info["episode_index"][i] == episodes[i]
            first, _ = single.reset(seed=1 + int(i), options={"episode": int(episodes[i])})
            np.testing.assert_array_equal(obs["vector"][i], first["vector"])
        now = terminated | truncated
        if now.any():
            assert info["_outcome"].tolist() == now.tolist()
            assert all(info["outcome"][i] is not None for i in np.flatnonzero(now))
            assert info["is_success"][now].tolist() == [o == "success" for o in info["outcome"][now]]
        else:
            assert "outcome" not in info
        ended = now
    assert autoresets >= n


def test_matches_single_envs_with_their_seeds():
    envs = shopfloor.make_vec("factory", 3)
    obs, info = envs.reset(seed=[7, None, 9])
    np.testing.assert_array_equal(info["episode_seed"], [7, 1, 9])
    for i, seed in enumerate([7, 1, 9]):
        single, _ = shopfloor.make("factory").reset(seed=seed)
        np.testing.assert_array_equal(obs["vector"][i], single["vector"])


def test_reset_mask_resets_only_the_masked():
    envs = shopfloor.make_vec("corridor", 3)
    envs.reset(seed=0)
    stepped, *_ = envs.step(np.array([0, 0, 0]))
    obs, info = envs.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(info["step"], [1, 0, 1])
    np.testing.assert_array_equal(obs["vector"][0], stepped["vector"][0])
    np.testing.assert_array_equal(info["episode_index"], [0, 1, 0])


def test_thread_count_does_not_change_results():
    actions = np.array(seeded_actions(3, 20 * 4, seed=8)).reshape(20, 4)
    one = rollout(shopfloor.make_vec("factory_people", 4, num_threads=1, **SHORT), actions, seed=3)
    two = rollout(shopfloor.make_vec("factory_people", 4, num_threads=2, **SHORT), actions, seed=3)
    assert_same(one, two)


def test_gymnasium_make_vec_uses_the_native_env():
    envs = gymnasium.make_vec("shopfloor/Corridor-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(envs, shopfloor.ShopfloorVecEnv)
    obs, _ = envs.reset(seed=0)
    assert obs["vector"].shape[0] == 2


def test_matches_async_vector_env():
    n = 2
    native = shopfloor.make_vec("corridor", n, **SHORT)
    asyncenv = gymnasium.vector.AsyncVectorEnv(
        [lambda: shopfloor.make("corridor", **SHORT) for _ in range(n)], context="fork"
    )
    try:
        actions = np.array(seeded_actions(3, 12 * n, seed=6)).reshape(12, n)
        assert_same(rollout(native, actions, seed=4), rollout(asyncenv, actions, seed=4))
    finally:
        asyncenv.close()
