"""Shared fixtures: the repository layout, seeded action sequences and a tiny trained
checkpoint."""

from __future__ import annotations

import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def repo() -> pathlib.Path:
    """The repository root (scenarios/, tests/scenarios/broken/, ...)."""
    return REPO


def seeded_actions(n_actions: int, count: int, seed: int) -> list[int]:
    """``count`` uniform actions from a seeded NumPy generator."""
    return np.random.default_rng(seed).integers(0, n_actions, size=count).tolist()


#: A training config that writes a corridor checkpoint in a few seconds (it needs no skill: the
#: tests check loading, compatibility and that Python and Rust agree on its greedy actions).
TINY_TRAIN_CONFIG = """(
    fusion: "late",
    seed: 1,
    total_steps: 600,
    network: (hidden: 32, vector_hidden: 16),
    learning_starts: 200,
    train_freq: 4,
    eval: (every_steps: 100000, episodes: 1, seed: 7, final_episodes: 2),
    checkpoint_every: 100000,
    save_replay: false,
)
"""


def _shopfloor_cli() -> pathlib.Path | None:
    """The `shopfloor` binary: $SHOPFLOOR_BIN (python/ci.sh sets it to the one `cargo test
    --workspace` built), else the dev build under $CARGO_TARGET_DIR or target/."""
    explicit = os.environ.get("SHOPFLOOR_BIN")
    if explicit:
        return pathlib.Path(explicit)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    candidate = target / "debug" / "shopfloor"
    return candidate if candidate.exists() else None


@pytest.fixture(scope="session")
def trained_corridor(tmp_path_factory) -> pathlib.Path:
    """A run folder of `shopfloor train corridor` with a tiny config (its
    `checkpoint.safetensors`, and the exported policy `policy.safetensors`)."""
    cli = _shopfloor_cli()
    if cli is None:
        pytest.skip("no shopfloor binary to train a checkpoint with: set SHOPFLOOR_BIN or build the workspace")
    root = tmp_path_factory.mktemp("train")
    config = root / "tiny.ron"
    config.write_text(TINY_TRAIN_CONFIG)
    run = root / "run"
    subprocess.run(
        [str(cli), "train", "corridor", "--config", str(config), "--out", str(run), "--export", str(root / "policy.safetensors")],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return run
