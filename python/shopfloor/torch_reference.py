"""A reference PyTorch module for shopfloor's Q-network checkpoints (``docs/learning.md``,
"Checkpoints"): loads a ``.safetensors`` policy into plain ``torch.nn`` layers and computes the
same Q-values as ``Policy.q_values`` (to float32 rounding). Needs ``torch`` and ``safetensors``;
the ``shopfloor`` package itself never imports this module.

    from shopfloor.torch_reference import load_qnet
    net = load_qnet("assets/policy_late.safetensors")
    q = net(torch.from_numpy(obs["image"])[None], torch.from_numpy(obs["vector"])[None])

Covers the three built-in fusion strategies (``pure``, ``late``, ``interactive``) and ensemble
checkpoints (the mean of the members' Q-values).
"""

from __future__ import annotations

import json

import torch
from safetensors import safe_open
from torch import nn

#: Paper Table 1: (out channels, kernel, stride) of the three convolutions, each followed by ReLU.
TABLE1 = ((16, 5, 5), (32, 3, 2), (32, 2, 2))


def quantise(image: torch.Tensor) -> torch.Tensor:
    """Images as the network sees them: each value rounded to the nearest of 256 levels,
    ``floor(clip(x, 0, 1) * 255 + 0.5) / 255``, exactly as acting and the replay buffer do."""
    return torch.floor(image.clamp(0.0, 1.0) * 255.0 + 0.5) / 255.0


class QNet(nn.Module):
    """The Q-network of a shopfloor checkpoint, named as the checkpoint names its tensors
    (``online.`` prefix dropped): ``cnn.c1..c3`` (convolutions), ``fv`` (the 64-unit layer on the
    non-visual vector, the paper's FC1), ``m1..m3`` (interactive fusion's channel multipliers),
    ``f1`` (the 512-unit hidden layer), ``out`` (one Q-value per action)."""

    def __init__(self, network: dict):
        super().__init__()
        self.fusion = network["fusion"]
        image, vlen, actions = network["image"], network["vector_len"], network["actions"]
        hidden, vhidden = network["layers"]["hidden"], network["layers"]["vector_hidden"]
        features = 0
        if image is not None:
            cin, h, w = image
            convs = []
            for cout, k, s in TABLE1:
                convs.append(nn.Conv2d(cin, cout, k, stride=s))
                cin, h, w = cout, (h - k) // s + 1, (w - k) // s + 1
            self.cnn = nn.ModuleDict({f"c{i + 1}": c for i, c in enumerate(convs)})
            features = cin * h * w
        width = features
        if self.fusion in ("late", "interactive") and vlen > 0:
            self.fv = nn.Linear(vlen, vhidden)
            if self.fusion == "late":
                width += vhidden
        if self.fusion == "interactive":
            self.m = nn.ModuleList(nn.Linear(vhidden, c) for c, _, _ in TABLE1)
        self.f1 = nn.Linear(width, hidden)
        self.out = nn.Linear(hidden, actions)

    def features(self, image: torch.Tensor, multipliers=None) -> torch.Tensor:
        """The CNN on a quantised ``(B, C, H, W)`` batch, flattened in ``(C, H, W)`` order."""
        x = quantise(image)
        for i, conv in enumerate(self.cnn.values()):
            x = torch.relu(conv(x))
            if multipliers is not None:
                x = x * multipliers[i][:, :, None, None]
        return x.flatten(1)

    def forward(self, image: torch.Tensor | None, vector: torch.Tensor | None) -> torch.Tensor:
        """Q-values ``(B, A)`` for images ``(B, C, H, W)`` in ``[0, 1]`` and vectors ``(B, V)``."""
        if self.fusion == "pure":
            x = self.features(image)
        elif self.fusion == "late":
            parts = []
            if image is not None and hasattr(self, "cnn"):
                parts.append(self.features(image))  # image features first ...
            if hasattr(self, "fv"):
                parts.append(torch.relu(self.fv(vector)))  # ... then FC1 of the vector
            x = torch.cat(parts, dim=1)
        elif self.fusion == "interactive":
            v = torch.relu(self.fv(vector))
            x = self.features(image, [1.0 + torch.tanh(m(v)) for m in self.m])
        else:
            raise ValueError(f"unknown fusion {self.fusion!r}")
        return self.out(torch.relu(self.f1(x)))


class EnsembleQNet(nn.Module):
    """An ensemble checkpoint (``shopfloor policy ensemble``): its members' Q-values averaged,
    as ``Policy.q_values`` computes them."""

    def __init__(self, members: list[QNet]):
        super().__init__()
        self.members = nn.ModuleList(members)

    def forward(self, image: torch.Tensor | None, vector: torch.Tensor) -> torch.Tensor:
        return torch.stack([m(image, vector) for m in self.members]).mean(dim=0)


def _state(f, prefix: str) -> dict:
    state = {}
    for name in f.keys():
        if not name.startswith(prefix):
            continue
        key = name[len(prefix) :]
        if key.startswith("m") and key[1].isdigit():  # m1.weight -> m.0.weight
            key = f"m.{int(key[1]) - 1}{key[2:]}"
        state[key] = f.get_tensor(name)
    return state


def load_qnet(path: str) -> QNet | EnsembleQNet:
    """A :class:`QNet` with the weights of a shopfloor policy checkpoint (a ``.safetensors``
    file: ``assets/policy_late.safetensors``, a run's ``best.safetensors``), or for an ensemble
    checkpoint an :class:`EnsembleQNet` of its members (``.members[i]`` is member ``i``)."""
    with safe_open(path, framework="pt") as f:
        meta = json.loads(f.metadata()["shopfloor"])
        if meta["kind"] == "Ensemble":
            members = []
            for i in range(len(meta["ensemble"]["members"])):
                net = QNet(meta["network"])
                net.load_state_dict(_state(f, f"member.{i}.online."), strict=True)
                members.append(net)
            return EnsembleQNet(members).eval()
        net = QNet(meta["network"])
        net.load_state_dict(_state(f, "online."), strict=True)
    return net.eval()
