"""The HyPoGen computation as first written: one small op per layer and block, factors concatenated as they grow.

Kept as the independent reference for the stacked implementation in ``training/modules/hypernet.py``: it reads
the same parameters (block k, layer i of each stacked tensor) and must give the same theta.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from hypergoal.training.modules.lowrank import EPS, LowRankLayer, LowRankTheta


def _probe(layer: LowRankLayer, u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """U^T W V for probes u (out, r), v (in, r) -> (B, r, r)."""
    res = (u.T @ layer.w0 @ v).unsqueeze(0)
    if layer.a is not None:
        ua = u.T @ layer.a
        bv = layer.b.transpose(1, 2) @ v
        res = res + (ua * layer.coef.unsqueeze(1)) @ bv
        res = res - layer.shift.view(-1, 1, 1) * torch.outer(u.sum(0), v.sum(0))
    return res.expand(layer.bias.shape[0], -1, -1)


def _add_normalised(layer: LowRankLayer, a: torch.Tensor, b: torch.Tensor, step: torch.Tensor) -> None:
    """Add step * LayerNorm(a b^T), normalised over the whole (out, in) tensor per sample."""
    n = a.shape[1] * b.shape[1]
    total = (a.sum(1) * b.sum(1)).sum(-1)
    sq = ((a.transpose(1, 2) @ a) * (b.transpose(1, 2) @ b)).sum((1, 2))
    mean = total / n
    var = (sq / n - mean ** 2).clamp_min(0.0)
    layer.add(a, b, step / torch.sqrt(var + EPS), mean)


def _norm_vector(x: torch.Tensor) -> torch.Tensor:
    return (x - x.mean(-1, keepdim=True)) / torch.sqrt(x.var(-1, unbiased=False, keepdim=True) + EPS)


def reference_theta(hyper, cond: torch.Tensor) -> LowRankTheta:
    """theta of ``hyper`` (a HyPoGen) for ``cond`` (B, cond_dim), computed layer by layer, block by block."""
    batch, r = cond.shape[0], hyper.rank
    specs = hyper.layout.layers
    layers = [LowRankLayer(w, b.expand(batch, -1))
              for w, b in zip(hyper.template.weights, hyper.template.biases, strict=True)]

    def linear(x, weight, bias):  # the stacked weights are stored in x @ W orientation
        return x @ weight + bias

    for k in range(hyper.n_blocks):
        step = hyper.steps[k]
        codes = []
        for i, layer in enumerate(layers):
            u, v = hyper.probe_out[i][k], hyper.probe_in[i][k]
            probe = _probe(layer, u, v).flatten(1)
            bias_probe = layer.bias @ u
            codes.append(F.silu(linear(torch.cat([probe, bias_probe], dim=-1), hyper.encode_weight[k, i],
                                       hyper.encode_bias[k, i])))
        hidden = [F.silu(linear(cond, hyper.alpha_weight[:, k, 0], hyper.alpha_bias[k, 0]))]
        for i in range(len(specs)):
            hidden.append(F.silu(linear(torch.cat([hidden[-1], codes[i]], dim=-1), hyper.forward_weight[k, i],
                                        hyper.forward_bias[k, i])))
        grad = linear(cond, hyper.alpha_weight[:, k, 1], hyper.alpha_bias[k, 1])
        for i in reversed(range(len(specs))):
            grad = F.silu(linear(torch.cat([grad, hidden[i], codes[i]], dim=-1), hyper.backward_weight[k, i],
                                 hyper.backward_bias[k, i]))
            s = specs[i]
            out = hyper.decode[i](grad)
            a = out[:, : s.out_dim * r].view(-1, s.out_dim, r)
            b = out[:, s.out_dim * r: (s.out_dim + s.in_dim) * r].view(-1, s.in_dim, r)
            _add_normalised(layers[i], a, b, step.expand(batch))
            layers[i].bias = layers[i].bias + step * _norm_vector(out[:, (s.out_dim + s.in_dim) * r:])
    return LowRankTheta(hyper.layout, layers)
