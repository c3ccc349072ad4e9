"""Checkpoints for PyTorch and NumPy users (docs/learning.md, "Checkpoints"): the shipped
policy's safetensors file, read with the ``safetensors`` package and run by an independent NumPy
forward pass written from the documentation, gives ``Policy.q_values`` to 1e-5; the reference
PyTorch module in ``shopfloor.torch_reference`` does too; the greedy action is the first largest
Q-value."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
from safetensors.numpy import load_file
from safetensors import safe_open

import shopfloor

REPO = pathlib.Path(__file__).resolve().parents[2]
SHIPPED = REPO / "assets" / "policy_late.safetensors"


def conv_relu(x: np.ndarray, w: np.ndarray, b: np.ndarray, stride: int) -> np.ndarray:
    """Valid cross-correlation of ``x (C, H, W)`` with ``w (O, C, k, k)``, then ReLU."""
    o, c, k, _ = w.shape
    oh, ow = (x.shape[1] - k) // stride + 1, (x.shape[2] - k) // stride + 1
    out = np.empty((o, oh, ow), dtype=np.float64)
    for i in range(oh):
        for j in range(ow):
            patch = x[:, i * stride : i * stride + k, j * stride : j * stride + k]
            out[:, i, j] = np.tensordot(w, patch, axes=([1, 2, 3], [0, 1, 2]))
    return np.maximum(out + b[:, None, None], 0.0)


def numpy_late_q(tensors: dict[str, np.ndarray], image: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """Late fusion as docs/learning.md describes it, in float64."""
    t = {k.removeprefix("online."): v.astype(np.float64) for k, v in tensors.items()}
    x = np.floor(np.clip(image.astype(np.float64), 0.0, 1.0) * 255.0 + 0.5) / 255.0
    for name, stride in (("c1", 5), ("c2", 2), ("c3", 2)):
        x = conv_relu(x, t[f"cnn.{name}.weight"], t[f"cnn.{name}.bias"], stride)
    features = x.reshape(-1)  # (C, H, W) order
    fv = np.maximum(t["fv.weight"] @ vector + t["fv.bias"], 0.0)
    h = np.maximum(t["f1.weight"] @ np.concatenate([features, fv]) + t["f1.bias"], 0.0)
    return t["out.weight"] @ h + t["out.bias"]


def observations(n: int):
    """Observations along a scripted drive through factory (varied images and vectors)."""
    env = shopfloor.make("factory")
    driver = shopfloor.policies.scripted()
    obs, _ = env.reset(seed=11)
    driver.reset(env)
    out = [obs]
    for _ in range(n - 1):
        obs, _, terminated, truncated, _ = env.step(driver.act(env))
        out.append(obs)
        if terminated or truncated:
            obs, _ = env.reset()
            driver.reset(env)
    return env, out


def test_metadata_describes_the_network():
    with safe_open(str(SHIPPED), framework="np") as f:
        meta = json.loads(f.metadata()["shopfloor"])
        names = sorted(f.keys())
    assert meta["network"] == {
        "fusion": "late",
        "image": [3, 64, 64],
        "vector_len": 15,
        "actions": 3,
        "layers": {"hidden": 512, "vector_hidden": 64},
    }
    assert names == sorted(
        f"online.{layer}.{p}" for layer in ("cnn.c1", "cnn.c2", "cnn.c3", "fv", "f1", "out") for p in ("weight", "bias")
    )


def test_numpy_forward_pass_matches_q_values():
    tensors = load_file(str(SHIPPED))
    env, obs_list = observations(40)
    policy = shopfloor.policies.load(SHIPPED, env=env)
    worst = 0.0
    for obs in obs_list:
        q = policy.q_values(obs)
        assert q.shape == (3,) and q.dtype == np.float32
        ref = numpy_late_q(tensors, obs["image"], obs["vector"])
        worst = max(worst, float(np.max(np.abs(q - ref))))
    assert worst < 1e-5, f"largest |q - numpy| = {worst}"


def test_greedy_action_is_the_first_largest_q_value():
    env, _ = observations(1)
    policy = shopfloor.policies.load(SHIPPED, env=env)
    obs, _ = env.reset(seed=5)
    policy.reset(env)
    for _ in range(30):
        action = policy.act(env)
        assert action == int(np.argmax(policy.q_values(obs)))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break


def test_batched_q_values_equal_single_ones():
    env, obs_list = observations(5)
    policy = shopfloor.policies.load(SHIPPED, env=env)
    batch = {k: np.stack([o[k] for o in obs_list]) for k in ("image", "vector")}
    q = policy.q_values(batch)
    assert q.shape == (5, 3)
    # Equal up to float32 rounding: the matrix products block differently by batch size.
    for i, obs in enumerate(obs_list):
        np.testing.assert_allclose(q[i], policy.q_values(obs), rtol=0, atol=1e-6)


def test_q_values_errors():
    env, obs_list = observations(1)
    with pytest.raises(ValueError, match="scripted policy has no Q-values"):
        shopfloor.policies.scripted().q_values(obs_list[0])
    policy = shopfloor.policies.load(SHIPPED, env=env)
    with pytest.raises(ValueError, match="vector has 4 values, the network expects 15"):
        policy.q_values({"vector": np.zeros(4), "image": obs_list[0]["image"]})
    with pytest.raises(TypeError, match="observation dict"):
        policy.q_values(np.zeros(15))


def test_torch_reference_module_matches_q_values():
    torch = pytest.importorskip("torch")
    from shopfloor.torch_reference import load_qnet

    net = load_qnet(str(SHIPPED))
    env, obs_list = observations(20)
    policy = shopfloor.policies.load(SHIPPED, env=env)
    images = torch.from_numpy(np.stack([o["image"] for o in obs_list]))
    vectors = torch.from_numpy(np.stack([o["vector"] for o in obs_list]))
    with torch.no_grad():
        q_torch = net(images, vectors).numpy()
    q = policy.q_values({"image": images.numpy(), "vector": vectors.numpy()})
    assert np.max(np.abs(q - q_torch)) < 1e-5


def test_torch_reference_ensemble_matches_q_values():
    """The shipped generalist is an ensemble checkpoint: ``load_qnet`` gives the mean of its
    members' Q-values, as ``Policy.q_values`` does, and its members differ."""
    torch = pytest.importorskip("torch")
    from shopfloor.torch_reference import EnsembleQNet, load_qnet

    general = REPO / "assets" / "policy_general.safetensors"
    net = load_qnet(str(general))
    assert isinstance(net, EnsembleQNet) and len(net.members) >= 2
    env = shopfloor.make("warehouse")
    policy = shopfloor.policies.load(general, env=env)
    obs_list = []
    obs, _ = env.reset(seed=4)
    for step in range(40):
        obs_list.append(obs)
        obs, _, terminated, truncated, _ = env.step(step % 3)
        if terminated or truncated:
            obs, _ = env.reset()
    vectors = torch.from_numpy(np.stack([o["vector"] for o in obs_list]))
    with torch.no_grad():
        q_torch = net(None, vectors).numpy()
        q_first = net.members[0](None, vectors).numpy()
    q = policy.q_values({"vector": vectors.numpy()})
    assert np.max(np.abs(q - q_torch)) < 1e-5
    assert np.max(np.abs(q - q_first)) > 1e-3
