"""Optimisation-style hypernetwork (HyPoGen): theta is refined from a learned template by K blocks.

theta^k = theta^(k-1) + eta_k * delta^k. In a block, each layer's current weights are encoded to a small vector
e_l (through factorised probes U_l^T W_l V_l), a pseudo-forward pass runs from the conditioning embedding through
[h, e_l] layer by layer, a pseudo-backward pass from a learned "output gradient" g(alpha) produces one update code
per layer, and a low-rank decoder maps each code to a weight-shaped update A B^T, normalised over the whole tensor
(LayerNorm without affine); the decoders are shared by the blocks by default. Every layer of the target MLP is
generated. Weights stay factorised (:mod:`.lowrank`), so neither training nor the probes ever build dense
per-sample matrices.
The baseline HyperZero (direct per-layer heads) lives here too.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

from hypergoal.theta import ThetaLayout
from hypergoal.training.modules.lowrank import EPS, LowRankLayer, LowRankTheta
from hypergoal.training.modules.mlp import MLP


class Template(nn.Module):
    """The learned starting point theta^0: per layer W (out, in) and b (out,), default Linear initialisation."""

    def __init__(self, layout: ThetaLayout):
        super().__init__()
        self.layout = layout
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for s in layout.layers:
            w = torch.empty(s.out_dim, s.in_dim)
            nn.init.kaiming_uniform_(w, a=math.sqrt(5))
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.zeros(s.out_dim)))

    def start(self, batch: int) -> list[LowRankLayer]:
        return [LowRankLayer(w, b.expand(batch, -1)) for w, b in zip(self.weights, self.biases, strict=True)]


def _split_factors(out: torch.Tensor, out_dim: int, in_dim: int, rank: int):
    """Decoder output (B, rank*(out+in) + out) -> A (B, out, r), B (B, in, r), bias update (B, out)."""
    a = out[:, : out_dim * rank].view(-1, out_dim, rank)
    b = out[:, out_dim * rank: (out_dim + in_dim) * rank].view(-1, in_dim, rank)
    return a, b, out[:, (out_dim + in_dim) * rank:]


def _norm_vector(x: torch.Tensor) -> torch.Tensor:
    return (x - x.mean(-1, keepdim=True)) / torch.sqrt(x.var(-1, unbiased=False, keepdim=True) + EPS)


def make_decoders(layout: ThetaLayout, width: int, rank: int) -> nn.ModuleList:
    """One decoder per target layer: update code (width,) -> factors A, B and a bias update."""
    return nn.ModuleList([nn.Linear(width, rank * (s.out_dim + s.in_dim) + s.out_dim) for s in layout.layers])


class RefineBlock(nn.Module):
    """One refinement step: reads alpha and the current layers, adds eta * normalised updates to every layer."""

    def __init__(self, layout: ThetaLayout, cond_dim: int, width: int, rank: int, probe_rank: int,
                 decoders: nn.ModuleList | None = None):
        super().__init__()
        self.layers = layout.layers
        self.rank = rank
        self.probe_out = nn.ParameterList([nn.Parameter(torch.randn(s.out_dim, probe_rank) / math.sqrt(s.out_dim))
                                           for s in self.layers])
        self.probe_in = nn.ParameterList([nn.Parameter(torch.randn(s.in_dim, probe_rank) / math.sqrt(s.in_dim))
                                          for s in self.layers])
        self.encode = nn.ModuleList([nn.Linear(probe_rank * probe_rank + probe_rank, width) for _ in self.layers])
        self.start = nn.Linear(cond_dim, width)
        self.forward_steps = nn.ModuleList([nn.Linear(2 * width, width) for _ in self.layers])
        self.output_grad = nn.Linear(cond_dim, width)
        self.backward_steps = nn.ModuleList([nn.Linear(3 * width, width) for _ in self.layers])
        self.decode = decoders if decoders is not None else make_decoders(layout, width, rank)

    def forward(self, alpha: torch.Tensor, layers: list[LowRankLayer], step: torch.Tensor) -> None:
        codes = []
        for i, layer in enumerate(layers):
            probe = layer.probe(self.probe_out[i], self.probe_in[i]).flatten(1)
            bias_probe = layer.bias @ self.probe_out[i]
            codes.append(F.silu(self.encode[i](torch.cat([probe, bias_probe], dim=-1))))
        hidden = [F.silu(self.start(alpha))]
        for i, fwd in enumerate(self.forward_steps):
            hidden.append(F.silu(fwd(torch.cat([hidden[-1], codes[i]], dim=-1))))
        grad = self.output_grad(alpha)
        for i in reversed(range(len(self.layers))):
            grad = F.silu(self.backward_steps[i](torch.cat([grad, hidden[i], codes[i]], dim=-1)))
            s = self.layers[i]
            a, b, d_bias = _split_factors(self.decode[i](grad), s.out_dim, s.in_dim, self.rank)
            layers[i].add_normalised(a, b, step.expand(alpha.shape[0]))
            layers[i].bias = layers[i].bias + step * _norm_vector(d_bias)


class HyPoGen(nn.Module):
    """Conditioning (B, cond_dim) -> target-MLP weights (factorised) through ``blocks`` refinement steps."""

    def __init__(self, layout: ThetaLayout, cond_dim: int, *, blocks: int = 8, width: int = 64, rank: int = 4,
                 probe_rank: int = 4, step_init: float = 1e-2, share_decoders: bool = True):
        super().__init__()
        self.layout = layout
        self.template = Template(layout)
        # The decoders hold most of the parameters; sharing them across blocks keeps the hypernetwork small enough
        # for the per-step budget while every block keeps its own probes, pseudo-passes and step size.
        shared = make_decoders(layout, width, rank) if share_decoders else None
        self.blocks = nn.ModuleList([RefineBlock(layout, cond_dim, width, rank, probe_rank, shared)
                                     for _ in range(blocks)])
        self.steps = nn.Parameter(torch.full((blocks,), step_init))

    def forward(self, cond: torch.Tensor) -> LowRankTheta:
        layers = self.template.start(cond.shape[0])
        for k, block in enumerate(self.blocks):
            block(cond, layers, self.steps[k])
        return LowRankTheta(self.layout, layers)


class HyperZeroHeads(nn.Module):
    """Baseline: direct per-layer heads from the conditioning, W_l = W0_l + A_l(alpha) B_l(alpha)^T / sqrt(r)."""

    def __init__(self, layout: ThetaLayout, cond_dim: int, *, width: int = 256, rank: int = 8):
        super().__init__()
        self.layout = layout
        self.rank = rank
        self.template = Template(layout)
        self.trunk = MLP([cond_dim, width, width])
        self.heads = nn.ModuleList([nn.Linear(width, rank * (s.out_dim + s.in_dim) + s.out_dim)
                                    for s in layout.layers])
        for head in self.heads:  # small start, near the template
            nn.init.normal_(head.weight, std=1e-3)
            nn.init.zeros_(head.bias)

    def forward(self, cond: torch.Tensor) -> LowRankTheta:
        h = F.silu(self.trunk(cond))
        layers = self.template.start(cond.shape[0])
        scale = torch.full((cond.shape[0],), 1.0 / math.sqrt(self.rank))
        zero = torch.zeros(cond.shape[0])
        for s, head, layer in zip(self.layout.layers, self.heads, layers, strict=True):
            a, b, d_bias = _split_factors(head(h), s.out_dim, s.in_dim, self.rank)
            layer.add(a, b, scale, zero)
            layer.bias = layer.bias + d_bias
        return LowRankTheta(self.layout, layers)
