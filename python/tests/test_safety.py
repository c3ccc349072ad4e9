"""The safety arbiter from Python: `safety="oracle"` brakes the scripted follower among people
(the arbiter's metrics appear in `info`), `safety="off"` leaves the policy's command final, and
a detector checkpoint that is not there is a clear error."""

from __future__ import annotations

import json
import pathlib

import pytest

import shopfloor
from shopfloor._overrides import overrides_json

# The arbiter (crates/shopfloor_safety/src/arbiter.rs) comes from another branch; before it is
# merged the `safety` section is parsed but nothing reads it. Once the file is in the checkout
# these tests run (and must pass).
REPO = pathlib.Path(__file__).resolve().parents[2]
needs_arbiter = pytest.mark.skipif(
    not (REPO / "crates" / "shopfloor_safety" / "src" / "arbiter.rs").exists(),
    reason="the safety arbiter (crates/shopfloor_safety) is not in this checkout yet",
)

PEOPLE = {"people__count": 6}


def _episode(safety, seed):
    env = shopfloor.make("factory_people", safety=safety, **PEOPLE)
    result = shopfloor.policies.scripted().run_episode(env, seed=seed)
    env.reset(seed=seed)
    _, _, _, _, info = env.step(0)
    return result, info


@pytest.mark.parametrize(
    "value, mode",
    [
        ("off", "Off"),
        ("Oracle", "Oracle"),
        ("detector:runs/det/detector.safetensors", {"Detector": "runs/det/detector.safetensors"}),
        ("runs/det/detector.safetensors", {"Detector": "runs/det/detector.safetensors"}),
    ],
)
def test_safety_strings_map_to_the_scenario_section(value, mode):
    assert json.loads(overrides_json({"safety": value})) == {"safety": {"mode": mode}}


@needs_arbiter
def test_oracle_brakes_near_people():
    interventions = 0.0
    for seed in range(4):
        oracle, info = _episode("oracle", seed)
        off, off_info = _episode("off", seed)
        assert "safety.interventions" in info["metrics"]
        assert not any(k.startswith("safety.") for k in off_info["metrics"])
        interventions += oracle["metrics"]["safety.interventions"]
        if oracle["metrics"]["safety.interventions"] > 0:
            assert oracle["metrics"]["safety.braking_time_s"] > 0
    assert interventions > 0, "the oracle never braked among six people in four episodes"


@needs_arbiter
def test_oracle_in_the_vector_env():
    envs = shopfloor.make_vec("factory_people", num_envs=2, safety="oracle", **PEOPLE)
    envs.reset(seed=0)
    envs.step([0, 0])
    envs.close()


@needs_arbiter
def test_missing_detector_checkpoint():
    with pytest.raises(ValueError, match="safety.mode"):
        env = shopfloor.make("factory_people", safety="detector:nowhere/detector.safetensors")
        env.reset(seed=0)
        env.step(0)


def test_detector_needs_a_path():
    with pytest.raises(ValueError, match="detector:PATH"):
        shopfloor.make("factory_people", safety="detector:")


@needs_arbiter
def test_the_scenario_hash_follows_the_detector_bytes_not_its_path(tmp_path, monkeypatch):
    shipped = REPO / "assets" / "detector.safetensors"
    copy = tmp_path / "sub" / "renamed.safetensors"
    copy.parent.mkdir()
    copy.write_bytes(shipped.read_bytes())
    monkeypatch.chdir(tmp_path)
    hashes = {
        shopfloor.make("factory_people", safety=f"detector:{spelling}").native.scenario_hash
        for spelling in [shipped, "sub/renamed.safetensors", "./sub/../sub/renamed.safetensors"]
    }
    assert len(hashes) == 1, hashes
    plain = shopfloor.make("factory_people").native.scenario_hash
    assert plain not in hashes
    # Other bytes, another identity.
    copy.write_bytes(shipped.read_bytes()[:-4] + b"\0\0\0\0")
    other = shopfloor.make("factory_people", safety="detector:sub/renamed.safetensors").native.scenario_hash
    assert other not in hashes


def test_the_route_shield_is_a_plugin_section_from_python():
    """`plugins.shield` as its RON text turns the route shield on: driving forward from the
    factory's start, it steps in before the robot reaches a solid and counts it; a bad value
    is the builder's located message."""
    env = shopfloor.make("factory", **{"plugins.shield": "(pose: Truth)"})
    env.reset(seed=0)
    for _ in range(200):
        _, _, terminated, truncated, info = env.step(0)
        if terminated or truncated:
            break
    assert info["metrics"]["shield.interventions"] > 0
    assert info["metrics"]["collision.wall"] == 0
    assert info["metrics"]["collision.obstacle"] == 0
    plain = shopfloor.make("factory")
    plain.reset(seed=0)
    _, _, _, _, plain_info = plain.step(0)
    assert "shield.interventions" not in plain_info["metrics"]
    with pytest.raises(ValueError, match=r"plugins\.shield\.margin_m"):
        shopfloor.make("factory", **{"plugins.shield": "(margin_m: 5.0)"})
