"""Policies from Python: the scripted follower solves the bundled missions when run in Rust,
driving it step by step from Python gives the same episode, and misuse raises."""

from __future__ import annotations

import pytest

import shopfloor


@pytest.mark.parametrize("name", ["corridor", "factory"])
def test_scripted_policy_solves_the_mission(name):
    env = shopfloor.make(name)
    result = shopfloor.policies.scripted().run_episode(env, seed=3, trajectory=True)
    assert result["outcome"] == "success" and result["success"] is True
    assert result["gates_passed"] == env.native.current()[1]["gates_total"]
    assert len(result["trajectory"]) == result["steps"] + 1


def test_stepping_from_python_matches_the_rust_episode():
    env = shopfloor.make("factory")
    policy = shopfloor.policies.scripted()
    rust = policy.run_episode(env, seed=5, episode=2)
    env.reset(seed=5, options={"episode": 2})
    policy.reset(env)
    total, steps = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(policy.act(env))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    assert info["outcome"] == rust["outcome"]
    assert steps == rust["steps"]
    assert total == pytest.approx(rust["reward"], abs=1e-9)
    assert info["path_length"] == pytest.approx(rust["path_length"], abs=1e-12)


def test_random_policy_is_seeded():
    env = shopfloor.make("corridor")
    a = shopfloor.policies.random().run_episode(env, seed=1)
    b = shopfloor.policies.random().run_episode(env, seed=1)
    assert a == b
    c = shopfloor.policies.random().run_episode(env, seed=2)
    assert (c["steps"], c["reward"]) != (a["steps"], a["reward"])


def test_policies_accept_gymnasium_wrappers():
    import gymnasium

    env = gymnasium.make("shopfloor/Corridor-v0")
    env.reset(seed=0)
    assert 0 <= shopfloor.policies.scripted().act(env) < 3


def test_policy_misuse_raises():
    env = shopfloor.make("corridor")
    policy = shopfloor.policies.scripted()
    with pytest.raises(RuntimeError, match="reset"):
        policy.act(env)
    with pytest.raises(RuntimeError, match="reset"):
        policy.reset(env)
    with pytest.raises(TypeError, match="expected a shopfloor environment"):
        policy.act(object())


def test_policy_specs_parse_as_on_the_command_line(repo):
    env = shopfloor.make("corridor")
    a = shopfloor.policies.from_spec("scripted").run_episode(env, seed=3)
    b = shopfloor.policies.scripted().run_episode(env, seed=3)
    assert a == b
    late = shopfloor.policies.from_spec(
        f"checkpoint:{repo / 'assets' / 'policy_late.safetensors'}"
    )
    assert late.name.startswith("checkpoint")
    with pytest.raises(ValueError, match="unknown policy"):
        shopfloor.policies.from_spec("sometimes")


def test_a_plain_scenario_adopts_the_generalists_observation(repo):
    """The shipped generalist was trained on halls and warehouses (mixed.ron); factory.ron sets no
    observation section, so ``observation_from`` gives it the generalist's, and the policy passes
    it."""
    checkpoint = repo / "assets" / "policy_general.safetensors"
    env = shopfloor.make("factory", observation_from=checkpoint)
    assert "image" not in env.observation_space.spaces
    assert env.native.vector_names[:2] == ["yaw_rate", "wheel_speeds.left"]
    result = shopfloor.policies.load(checkpoint).run_episode(env, seed=3_000_000)
    assert result["outcome"] == "success"
    # Without it the default observation does not fit the checkpoint.
    with pytest.raises(ValueError, match="trained on no image"):
        shopfloor.policies.load(checkpoint).run_episode(shopfloor.make("factory"), seed=0)
    vec = shopfloor.make_vec("factory", 2, observation_from=checkpoint)
    assert vec.single_observation_space["vector"].shape == (69,)
