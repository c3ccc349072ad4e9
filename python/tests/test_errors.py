"""Bad arguments raise Python exceptions carrying the Rust message; nothing panics across the
boundary (a pyo3 PanicException derives from BaseException, so these `pytest.raises` would not
catch one and the test would fail)."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import shopfloor

BROKEN = sorted((pathlib.Path(__file__).resolve().parents[2] / "tests" / "scenarios" / "broken").glob("*.ron"))


def test_unknown_scenario_name():
    with pytest.raises(shopfloor.ScenarioError, match="no scenario file or bundled scenario named `nowhere`"):
        shopfloor.make("nowhere")
    assert issubclass(shopfloor.ScenarioError, ValueError)


def test_missing_scenario_file():
    with pytest.raises(ValueError, match="missing/file.ron: cannot read scenario"):
        shopfloor.make("missing/file.ron")


@pytest.mark.parametrize("path", BROKEN, ids=[p.stem for p in BROKEN])
def test_broken_scenario_files_name_the_file(path):
    with pytest.raises(ValueError) as e:
        shopfloor.make(path)
    assert str(path) in str(e.value)


def test_broken_scenarios_exist():
    assert len(BROKEN) >= 10


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"timing__max_stpes": 5}, r"no field `max_stpes` in `timing` \(fields: .*max_steps"),
        ({"bogus": 1}, "no field `bogus` in the scenario"),
        ({"timing": {"max_steps": "many"}}, "with overrides: override `timing`: timing.max_steps: a step count such as 1500, Auto"),
        ({"timing__physics_substeps": 0}, "physics_substeps"),
        ({"safety": {"mode": "Sometimes"}}, "unknown variant `Sometimes`"),
        ({"timing__control_period": float("nan")}, "override timing__control_period: NaN and infinity are not allowed"),
    ],
)
def test_bad_overrides(overrides, message):
    with pytest.raises(ValueError, match=message):
        shopfloor.make("corridor", **overrides)


def test_override_values_must_be_data():
    with pytest.raises(TypeError, match="not JSON data"):
        shopfloor.make("corridor", seed=object())


@pytest.mark.parametrize("action", [3, -1, 2**40, 2**70])
def test_actions_outside_the_space(action):
    env = shopfloor.make("corridor")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=rf"action {action} is outside the action space Discrete\(3\)"):
        env.step(action)


@pytest.mark.parametrize("action", [1.5, "0", None, True])
def test_actions_that_are_not_integers(action):
    env = shopfloor.make("corridor")
    env.reset(seed=0)
    with pytest.raises(TypeError, match="integer"):
        env.step(action)


def test_array_actions_of_the_wrong_shape():
    env = shopfloor.make("corridor")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="one integer"):
        env.step(np.array([0, 1]))
    with pytest.raises(ValueError, match="one integer"):
        env.step(np.array([0.0]))


def test_step_before_reset():
    env = shopfloor.make("corridor")
    with pytest.raises(RuntimeError, match="step called before reset"):
        env.step(0)


def test_step_after_the_end():
    env = shopfloor.make("corridor", timing__max_steps=2)
    env.reset(seed=0)
    env.step(0)
    env.step(0)
    with pytest.raises(RuntimeError, match=r"step called after the episode ended \(timeout\)"):
        env.step(0)
    env.reset()
    env.step(0)


def test_bad_seeds_and_options():
    env = shopfloor.make("corridor")
    with pytest.raises(ValueError):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(seed=0, options={"episdoe": 1})
    with pytest.raises(ValueError, match="episode"):
        env.reset(seed=0, options={"episode": -2})


def test_render_mode_is_refused():
    with pytest.raises(ValueError, match="headless"):
        shopfloor.make("corridor", render_mode="human")


def test_vector_env_arguments():
    with pytest.raises(ValueError, match="num_envs must be at least 1"):
        shopfloor.make_vec("corridor", 0)
    with pytest.raises(ValueError, match="num_threads"):
        shopfloor.make_vec("corridor", 2, num_threads=-1)
    with pytest.raises(shopfloor.ScenarioError, match="no scenario"):
        shopfloor.make_vec("nowhere", 2)
    envs = shopfloor.make_vec("corridor", 3)
    with pytest.raises(RuntimeError, match="step called before reset"):
        envs.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(RuntimeError, match="first reset must reset every"):
        envs.reset(options={"reset_mask": np.array([True, False, True])})
    with pytest.raises(ValueError, match="seed list has 2 entries"):
        envs.reset(seed=[1, 2])
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected actions of shape \(3,\)"):
        envs.step(np.zeros(4, dtype=np.int64))
    with pytest.raises(ValueError, match="integers"):
        envs.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"action 5 is outside the action space Discrete\(3\)"):
        envs.step(np.array([0, 5, 1]))
    with pytest.raises(ValueError, match=r"action -1 is outside"):
        envs.step(np.array([0, -1, 1]))
    with pytest.raises(ValueError, match="reset_mask must be a bool array"):
        envs.reset(options={"reset_mask": [1, 0, 1]})
    # The failed calls changed nothing: stepping still works.
    envs.step(np.array([0, 1, 2]))
