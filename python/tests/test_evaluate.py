"""`shopfloor.evaluate` over experiment files: the returned summary is the `summary.json`
written, does not depend on `jobs`, agrees with the episodes run one by one from Python, and a
broken experiment raises `shopfloor.ExperimentError` with the Rust message."""

from __future__ import annotations

import json

import pytest

import shopfloor

TINY = """(
    name: "tiny",
    description: "scripted vs random on the corridor",
    seeds: Range(start: 0, end: 4),
    episodes_per_seed: 1,
    arms: [
        (name: "scripted", scenario: "corridor", policy: "scripted"),
        (name: "random", scenario: "corridor", policy: "random", overrides: {"timing.max_steps": 60}),
    ],
)
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.ron"
    path.write_text(TINY)
    return path


def test_summary_is_summary_json_and_independent_of_jobs(tiny, tmp_path):
    out = tmp_path / "results"
    summary = shopfloor.evaluate(tiny, jobs=2, out=out)
    assert summary == json.loads((out / "summary.json").read_text())
    assert (out / "episodes.csv").exists() and (out / "summary.md").exists()
    assert summary["experiment"] == "tiny" and summary["episodes"] == 8
    assert [a["name"] for a in summary["arms"]] == ["scripted", "random"]
    scripted, random = summary["arms"]
    assert scripted["success_rate"]["value"] == 1.0 and scripted["episodes"] == 4
    assert random["success_rate"]["value"] < 1.0
    assert [{c["a"], c["b"]} for c in summary["comparisons"]] == [{"scripted", "random"}]
    # Without `out` the results go to a temporary folder; the numbers never depend on jobs.
    assert shopfloor.evaluate(tiny, jobs=1) == summary


def test_summary_matches_episodes_run_from_python(tiny):
    summary = shopfloor.evaluate(tiny, jobs=2)
    env = shopfloor.make("corridor")
    episodes = [shopfloor.policies.scripted().run_episode(env, seed=s) for s in range(4)]
    arm = summary["arms"][0]
    assert arm["reward"]["value"] == pytest.approx(sum(e["reward"] for e in episodes) / 4, abs=1e-9)
    assert arm["steps"]["value"] == pytest.approx(sum(e["steps"] for e in episodes) / 4)


def test_checkpoint_arm(trained_corridor, tmp_path):
    path = tmp_path / "ck.ron"
    path.write_text(
        f"""(
    name: "ck",
    seeds: Range(start: 0, end: 3),
    arms: [(name: "trained", scenario: "corridor", policy: "checkpoint:{trained_corridor / 'checkpoint.safetensors'}")],
)"""
    )
    summary = shopfloor.evaluate(path, jobs=2)
    env = shopfloor.make("corridor")
    policy = shopfloor.policies.load(trained_corridor, env=env)
    episodes = [policy.run_episode(env, seed=s) for s in range(3)]
    arm = summary["arms"][0]
    assert arm["episodes"] == 3
    assert sum(arm["outcomes"].values()) == 3
    assert arm["reward"]["value"] == pytest.approx(sum(e["reward"] for e in episodes) / 3, abs=1e-6)


def test_bad_experiments(tmp_path):
    with pytest.raises(shopfloor.ExperimentError, match="cannot read experiment"):
        shopfloor.evaluate(tmp_path / "missing.ron", jobs=1)
    syntax = tmp_path / "syntax.ron"
    syntax.write_text('(name: "x", seeds: Range(start: 0, end: 2), arms: [(name: "a" scenario: "corridor")])')
    with pytest.raises(shopfloor.ExperimentError, match=r"syntax.ron:1:\d+"):
        shopfloor.evaluate(syntax, jobs=1)
    policy = tmp_path / "policy.ron"
    policy.write_text('(name: "x", seeds: Range(start: 0, end: 2), arms: [(name: "a", scenario: "corridor", policy: "telepathy")])')
    with pytest.raises(shopfloor.ExperimentError, match=r"arms\[0\] \(`a`\)\.policy: unknown policy `telepathy`"):
        shopfloor.evaluate(policy, jobs=1)
    assert issubclass(shopfloor.ExperimentError, ValueError)


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_bad_jobs(tiny, jobs):
    with pytest.raises(ValueError, match="jobs must be a positive integer"):
        shopfloor.evaluate(tiny, jobs=jobs)


def test_resume_needs_out(tiny):
    with pytest.raises(ValueError, match="resume=True needs"):
        shopfloor.evaluate(tiny, jobs=1, resume=True)
