"""Trained checkpoints from Python (`shopfloor.policies.load`): a run folder and an exported
policy load, act greedily and deterministically, agree step by step with the episode Rust runs,
and a missing, corrupt or incompatible checkpoint raises a clear exception."""

from __future__ import annotations

import pathlib

import pytest

import shopfloor

REPO = pathlib.Path(__file__).resolve().parents[2]
SHIPPED = REPO / "assets" / "policy_late.safetensors"


def test_run_folder_and_exported_policy_load(trained_corridor):
    env = shopfloor.make("corridor")
    folder = shopfloor.policies.load(trained_corridor, env=env)
    exported = shopfloor.policies.load(trained_corridor.parent / "policy.safetensors", env=env)
    assert folder.name == exported.name == "checkpoint:late"
    assert folder.path == trained_corridor / "checkpoint.safetensors"
    meta = folder.checkpoint_meta
    assert meta["network"]["fusion"] == "late"
    assert meta["observation"]["vector_names"] == env.vector_names
    assert meta["observation"]["image_shape"] is None
    assert exported.checkpoint_meta["kind"] == "Policy"
    # The exported policy is the run's online network: the same greedy episodes.
    for seed in range(3):
        assert folder.run_episode(env, seed=seed) == exported.run_episode(env, seed=seed)
    assert shopfloor.policies.scripted().path is None
    assert shopfloor.policies.scripted().checkpoint_meta is None


def test_python_steps_match_the_rust_episode(trained_corridor):
    env = shopfloor.make("corridor")
    policy = shopfloor.policies.load(trained_corridor)
    for seed in (0, 4):
        rust = policy.run_episode(env, seed=seed, trajectory=True)
        obs, _ = env.reset(seed=seed)
        policy.reset(env)
        total, steps = 0.0, 0
        while True:
            action = policy.act(env)
            assert action == policy.act(env), "greedy actions are deterministic"
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            steps += 1
            if terminated or truncated:
                break
        assert (info["outcome"], steps) == (rust["outcome"], rust["steps"])
        assert total == pytest.approx(rust["reward"], abs=1e-9)


def test_missing_checkpoint():
    with pytest.raises(FileNotFoundError, match="nowhere/policy.safetensors: no checkpoint there"):
        shopfloor.policies.load("nowhere/policy.safetensors")


def test_corrupt_checkpoint(tmp_path):
    garbage = tmp_path / "garbage.safetensors"
    garbage.write_bytes(b"\x08\x00\x00\x00\x00\x00\x00\x00not json")
    with pytest.raises(shopfloor.CheckpointError, match="garbage.safetensors: corrupt or not a shopfloor checkpoint"):
        shopfloor.policies.load(garbage)
    assert issubclass(shopfloor.CheckpointError, ValueError)
    empty = tmp_path / "empty.safetensors"
    empty.write_bytes(b"")
    with pytest.raises(shopfloor.CheckpointError, match="empty.safetensors"):
        shopfloor.policies.load(empty)


def test_incompatible_env(trained_corridor):
    # factory observes the camera image; the corridor network was trained without one.
    factory = shopfloor.make("factory")
    with pytest.raises(shopfloor.CheckpointError, match="checkpoint does not match: the network was trained on no image"):
        shopfloor.policies.load(trained_corridor, env=factory)
    policy = shopfloor.policies.load(trained_corridor)
    factory.reset(seed=0)
    with pytest.raises(shopfloor.CheckpointError, match="does not match"):
        policy.act(factory)
    with pytest.raises(shopfloor.CheckpointError, match="does not match"):
        policy.run_episode(factory, seed=0)
    # Fewer actions than the network has is caught too.
    env = shopfloor.make("corridor", actions=[{"name": "forward", "v": 0.5, "w": 0.0}])
    with pytest.raises(shopfloor.CheckpointError, match="actions"):
        policy.run_episode(env, seed=0)


@pytest.mark.skipif(not SHIPPED.exists(), reason="assets/policy_late.safetensors is not in this checkout yet")
def test_shipped_policy_drives_the_factory():
    env = shopfloor.make("factory")
    policy = shopfloor.policies.load(SHIPPED, env=env)
    assert policy.name == "checkpoint:late"
    result = policy.run_episode(env, seed=0)
    assert result["outcome"] in {"success", "timeout"} or result["outcome"].startswith(("collision_", "miss_"))
    assert result == policy.run_episode(env, seed=0)
