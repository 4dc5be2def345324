"""A plain MLP and the functional, batched target MLP whose weights come from theta."""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from hypergoal.theta import ThetaLayout


class MLP(nn.Sequential):
    """Linear layers with SiLU between them (none after the last): dims (in, hidden..., out)."""

    def __init__(self, dims: tuple[int, ...] | list[int]):
        layers: list[nn.Module] = []
        for n, (i, o) in enumerate(zip(dims[:-1], dims[1:])):
            layers.append(nn.Linear(i, o))
            if n < len(dims) - 2:
                layers.append(nn.SiLU())
        super().__init__(*layers)


def target_mlp(theta: torch.Tensor, layout: ThetaLayout, x: torch.Tensor) -> torch.Tensor:
    """Run the target MLP with per-sample weights: theta (B, P), x (B, in) -> (B, out).

    Every layer of theta is used (no truncating zip over layers), and the last layer has no activation.
    """
    if theta.shape[-1] != layout.size:
        raise ValueError(f"theta has {theta.shape[-1]} values, the layout needs {layout.size}")
    h = x
    layers = layout.layers
    for n, s in enumerate(layers):
        w = theta[:, s.weight_offset:s.bias_offset].view(-1, s.out_dim, s.in_dim)
        b = theta[:, s.bias_offset:s.end]
        h = torch.baddbmm(b.unsqueeze(-1), w, h.unsqueeze(-1)).squeeze(-1)
        if n < len(layers) - 1:
            h = F.silu(h)
    return h
