"""The single environment: Gymnasium's checker, spaces, return types, terminated/truncated,
info, registration, and determinism against the Rust Env's own trajectory."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import shopfloor
from shopfloor import _native

from conftest import seeded_actions

SCENARIOS = list(shopfloor.BUNDLED_SCENARIOS)


def test_every_bundled_scenario_is_known():
    assert {"factory", "factory_people", "corridor"} <= set(SCENARIOS)


@pytest.mark.parametrize("name", SCENARIOS)
def test_gymnasium_check_env_passes_without_warnings(name):
    env = shopfloor.make(name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    messages = [str(w.message) for w in caught]
    assert messages == [], messages


@pytest.mark.parametrize("name", SCENARIOS)
def test_spaces_match_the_rust_env(name):
    env = shopfloor.make(name)
    native = env.native.observation_space
    assert isinstance(env.observation_space, spaces.Dict)
    assert list(env.observation_space.keys()) == [k for k, _ in native["spaces"]]
    vec = env.observation_space["vector"]
    assert vec.dtype == np.float32 and vec.shape == (len(env.vector_names),)
    desc = dict(native["spaces"])["vector"]
    np.testing.assert_array_equal(vec.low, desc["low"])
    np.testing.assert_array_equal(vec.high, desc["high"])
    if "image" in env.observation_space.spaces:
        img = env.observation_space["image"]
        assert img == spaces.Box(0.0, 1.0, (3, 64, 64), np.float32)
    assert env.action_space == spaces.Discrete(len(env.native.actions))


def test_reset_and_step_return_gymnasium_types():
    env = shopfloor.make("corridor")
    obs, info = env.reset(seed=3)
    assert isinstance(obs, dict) and isinstance(info, dict)
    assert obs["vector"].dtype == np.float32 and obs["vector"].flags["C_CONTIGUOUS"]
    assert obs in env.observation_space
    out = env.step(0)
    assert len(out) == 5
    obs, reward, terminated, truncated, info = out
    assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
    assert obs in env.observation_space
    for key in ("step", "time", "outcome", "gates_passed", "gates_total", "path_length",
                "episode_reward", "metrics", "episode_seed", "episode_index"):
        assert key in info, key
    assert info["step"] == 1 and info["outcome"] is None
    assert "is_success" not in info and "collision" not in info


def test_observations_are_fresh_arrays():
    env = shopfloor.make("corridor")
    first, _ = env.reset(seed=1)
    kept = first["vector"].copy()
    env.step(0)
    env.step(1)
    np.testing.assert_array_equal(first["vector"], kept)


def test_truncated_means_the_episode_limit():
    env = shopfloor.make("corridor", timing__max_steps=5)
    env.reset(seed=0)
    flags = [env.step(1)[2:4] for _ in range(5)]
    assert flags[:4] == [(False, False)] * 4
    assert flags[4] == (False, True)
    assert env.native.done
    info = env.native.current()[1]
    assert info["outcome"] == "timeout" and info["is_success"] is False and info["step"] == 5


def test_terminated_means_the_task_ended():
    # Driving straight down the 8 m corridor (20 m within the limit) ends the task before the
    # limit: through the gate, into a wall, or across the gate line outside the posts.
    env = shopfloor.make("corridor")
    env.reset(seed=0)
    for _ in range(env.max_steps):
        _, reward, terminated, truncated, info = env.step(0)
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["outcome"] != "timeout" and info["outcome"] is not None
    assert info["is_success"] == (info["outcome"] == "success")
    assert info["step"] < env.max_steps
    if info["outcome"].startswith("collision_"):
        assert info["collision"]["kind"] in ("Wall", "Obstacle", "Post", "Person")


@pytest.mark.parametrize("name", ["corridor", "factory", "factory_people"])
def test_trajectory_equals_the_rust_env(name):
    env = shopfloor.make(name)
    actions = seeded_actions(env.action_space.n, 120, seed=11)
    ref = _native.rollout(name, 42, actions)
    obs, _ = env.reset(seed=42)
    vectors, rewards, terminated, truncated = [obs["vector"]], [], [], []
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        vectors.append(obs["vector"])
        rewards.append(r)
        terminated.append(te)
        truncated.append(tr)
        if te or tr:
            break
    np.testing.assert_array_equal(np.stack(vectors), ref["vectors"])
    np.testing.assert_array_equal(np.array(rewards), ref["rewards"])
    np.testing.assert_array_equal(np.array(terminated), ref["terminated"])
    np.testing.assert_array_equal(np.array(truncated), ref["truncated"])
    if "images" in ref:
        assert len(ref["images"]) == len(vectors)


def test_seeded_reset_and_step_are_deterministic():
    a, b = shopfloor.make("factory_people"), shopfloor.make("factory_people")
    actions = seeded_actions(a.action_space.n, 60, seed=5)
    oa, _ = a.reset(seed=9)
    ob, _ = b.reset(seed=9)
    np.testing.assert_array_equal(oa["vector"], ob["vector"])
    for act in actions:
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0]["vector"], rb[0]["vector"])
        assert ra[1:4] == rb[1:4]
        if ra[2] or ra[3]:
            break
    # A different seed starts elsewhere.
    oc, _ = a.reset(seed=10)
    assert not np.array_equal(oc["vector"], oa["vector"])


def test_unseeded_reset_continues_with_the_next_episode():
    env = shopfloor.make("corridor")
    env.reset(seed=5)
    second, info = env.reset()
    assert (info["episode_seed"], info["episode_index"]) == (5, 1)
    direct, info = env.reset(seed=5, options={"episode": 1})
    assert (info["episode_seed"], info["episode_index"]) == (5, 1)
    np.testing.assert_array_equal(second["vector"], direct["vector"])


def test_numpy_actions_are_accepted():
    env = shopfloor.make("corridor")
    env.reset(seed=0)
    ref = shopfloor.make("corridor")
    ref.reset(seed=0)
    for a in (np.int64(2), np.array(1), np.array([0], dtype=np.int32), 2):
        np.testing.assert_array_equal(env.step(a)[0]["vector"], ref.step(int(np.asarray(a).item()))[0]["vector"])


@pytest.mark.parametrize("env_id", ["shopfloor/Factory-v0", "shopfloor/FactoryPeople-v0", "shopfloor/Corridor-v0"])
def test_gymnasium_make_works_after_import(env_id):
    env = gymnasium.make(env_id)
    assert env.spec.id == env_id
    assert isinstance(env.unwrapped, shopfloor.ShopfloorEnv)
    assert env.unwrapped.native.scenario_name == shopfloor.ENV_IDS[env_id]
    obs, info = env.reset(seed=0)
    assert obs in env.observation_space
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert obs in env.observation_space


def test_gymnasium_make_passes_overrides():
    env = gymnasium.make("shopfloor/Corridor-v0", timing__max_steps=7)
    assert env.unwrapped.max_steps == 7


def test_overrides_change_the_world():
    env = shopfloor.make("factory", timing={"max_steps": 33}, seed=4)
    assert env.max_steps == 33
    assert "max_steps: 33" in env.native.scenario_ron
    assert env.native.scenario_hash != shopfloor.make("factory").native.scenario_hash
    _, info = env.reset()
    assert info["episode_seed"] == 4
