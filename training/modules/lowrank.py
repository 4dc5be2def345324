"""Per-sample target-MLP weights kept in factorised form: W = W0 + sum_k c_k (A_k B_k^T - mu_k).

A hypernetwork whose updates are low rank never needs the dense (B, out, in) weights while training: the MLP's
matrix-vector products, the normalisation of each update over the whole tensor and the weight probes all follow
from the factors in O(rank * (out + in)) per sample. ``dense()`` gives the exact same weights for export and for
checking against the plain functional MLP.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from hypergoal.theta import ThetaLayout

EPS = 1e-5


@dataclass
class LowRankLayer:
    """One layer for a batch: w0 (out, in) shared, bias (B, out), plus low-rank terms kept concatenated:
    W = w0 + A diag(c) B^T - shift * ones, with A (B, out, R), B (B, in, R), c (B, R) and shift (B,)."""

    w0: torch.Tensor
    bias: torch.Tensor
    a: torch.Tensor | None = None
    b: torch.Tensor | None = None
    coef: torch.Tensor | None = None
    shift: torch.Tensor | None = None

    def add(self, a: torch.Tensor, b: torch.Tensor, coef: torch.Tensor, mean: torch.Tensor) -> None:
        """Add ``coef * (a b^T - mean)`` for a (B, out, r), b (B, in, r), coef and mean (B,)."""
        coef_r = coef.unsqueeze(-1).expand(-1, a.shape[-1])
        if self.a is None:
            self.a, self.b, self.coef, self.shift = a, b, coef_r, coef * mean
        else:
            self.a = torch.cat([self.a, a], -1)
            self.b = torch.cat([self.b, b], -1)
            self.coef = torch.cat([self.coef, coef_r], -1)
            self.shift = self.shift + coef * mean

    def add_normalised(self, a: torch.Tensor, b: torch.Tensor, step: torch.Tensor) -> None:
        """Add ``step * LayerNorm(a b^T)`` (normalised over the whole (out, in) tensor, per sample)."""
        n = a.shape[1] * b.shape[1]
        total = (a.sum(1) * b.sum(1)).sum(-1)                                # sum of all entries of a b^T
        sq = ((a.transpose(1, 2) @ a) * (b.transpose(1, 2) @ b)).sum((1, 2))  # squared Frobenius norm
        mean = total / n
        var = (sq / n - mean ** 2).clamp_min(0.0)
        self.add(a, b, step / torch.sqrt(var + EPS), mean)

    def matvec(self, x: torch.Tensor) -> torch.Tensor:
        """W x + bias for x (B, in) -> (B, out)."""
        out = x @ self.w0.T + self.bias
        if self.a is not None:
            inner = (x.unsqueeze(1) @ self.b).squeeze(1) * self.coef             # (B, R)
            out = out + (self.a @ inner.unsqueeze(-1)).squeeze(-1) - (self.shift * x.sum(-1)).unsqueeze(-1)
        return out

    def probe(self, u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        """U^T W V for probes u (out, r), v (in, r) -> (B, r, r)."""
        res = (u.T @ self.w0 @ v).unsqueeze(0)
        if self.a is not None:
            ua = u.T @ self.a                                                     # (B, r, R)
            bv = self.b.transpose(1, 2) @ v                                       # (B, R, r)
            res = res + (ua * self.coef.unsqueeze(1)) @ bv
            res = res - self.shift.view(-1, 1, 1) * torch.outer(u.sum(0), v.sum(0))
        return res.expand(self.bias.shape[0], -1, -1)

    def dense(self) -> torch.Tensor:
        """The weights (B, out, in)."""
        w = self.w0.expand(self.bias.shape[0], -1, -1)
        if self.a is not None:
            w = w + (self.a * self.coef.unsqueeze(1)) @ self.b.transpose(1, 2) - self.shift.view(-1, 1, 1)
        return w


@dataclass
class LowRankTheta:
    """All layers of the target MLP for a batch, in factorised form."""

    layout: ThetaLayout
    layers: list[LowRankLayer]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The target MLP: x (B, in) -> (B, out); SiLU between layers, none after the last."""
        h = x
        for n, layer in enumerate(self.layers):
            h = layer.matvec(h)
            if n < len(self.layers) - 1:
                h = F.silu(h)
        return h

    def dense(self) -> torch.Tensor:
        """theta (B, P) in ThetaLayout order (weights row-major, then bias, layer after layer)."""
        parts = []
        for layer in self.layers:
            w = layer.dense()
            parts += [w.reshape(w.shape[0], -1), layer.bias]
        return torch.cat(parts, dim=-1)
