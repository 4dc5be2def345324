"""Per-sample target-MLP weights kept in factorised form: W = W0 + sum_k c_k (A_k B_k^T - mu_k).

A hypernetwork whose updates are low rank never needs the dense (B, out, in) weights while training: the MLP's
matrix-vector products, the normalisation of each update over the whole tensor and the weight probes all follow
from the factors in O(rank * (out + in)) per sample. ``dense()`` gives the exact same weights for export and for
checking against the plain functional MLP. :class:`LowRankLayer` keeps the factors themselves (HyperZero);
:class:`CodedLayer` keeps a layer's updates as the codes of a linear decoder (HyPoGen).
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

    def matvec(self, x: torch.Tensor) -> torch.Tensor:
        """W x + bias for x (B, in) -> (B, out)."""
        out = x @ self.w0.T + self.bias
        if self.a is not None:
            inner = (x.unsqueeze(1) @ self.b).squeeze(1) * self.coef             # (B, R)
            out = out + (self.a @ inner.unsqueeze(-1)).squeeze(-1) - (self.shift * x.sum(-1)).unsqueeze(-1)
        return out

    def dense(self) -> torch.Tensor:
        """The weights (B, out, in)."""
        w = self.w0.expand(self.bias.shape[0], -1, -1)
        if self.a is not None:
            w = w + (self.a * self.coef.unsqueeze(1)) @ self.b.transpose(1, 2) - self.shift.view(-1, 1, 1)
        return w


@dataclass
class LowRankTheta:
    """All layers of the target MLP for a batch, in factorised form (:class:`LowRankLayer` s for HyperZero,
    :class:`CodedLayer` s for HyPoGen)."""

    layout: ThetaLayout
    layers: list[LowRankLayer] | list[CodedLayer]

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


@dataclass
class CodedLayer:
    """One layer whose K updates are kept as the codes fed to a shared linear decoder (HyPoGen):
    W = w0 + sum_k coef_k (A_k B_k^T - mean_k), A_k = reshape(dec_a @ [g_k, 1]) (out, r), B_k likewise (in, r).

    w0 (out, in); bias (B, out); codes (B, K, w+1), each code g_k with a 1 appended for the decoder's bias;
    coef (B, K); shift (B,) = sum_k coef_k mean_k; dec_a (out, r, w+1), dec_b (in, r, w+1).
    Since A_k and B_k are linear in g_k, W x needs two products with the decoder per layer, not K factor pairs:
    B_k^T x = (x . dec_b) g_k, and sum_k A_k c_k = dec_a . sum_k c_k g_k.
    """

    w0: torch.Tensor
    bias: torch.Tensor
    codes: torch.Tensor
    coef: torch.Tensor
    shift: torch.Tensor
    dec_a: torch.Tensor
    dec_b: torch.Tensor

    def matvec(self, x: torch.Tensor) -> torch.Tensor:
        """W x + bias for x (B, in) -> (B, out)."""
        rank, width = self.dec_b.shape[1:]
        xb = (x @ self.dec_b.flatten(1)).view(-1, rank, width)                  # (B, r, w+1)
        inner = (self.codes @ xb.transpose(1, 2)) * self.coef.unsqueeze(-1)      # (B, K, r): c_k B_k^T x
        mixed = inner.transpose(1, 2) @ self.codes                               # (B, r, w+1)
        return (x @ self.w0.T + self.bias + mixed.flatten(1) @ self.dec_a.flatten(1).T
                - (self.shift * x.sum(-1)).unsqueeze(-1))

    def dense(self) -> torch.Tensor:
        """The weights (B, out, in), as one product of two (B, K*r + 1, .) factors: the K updates' A_k c_k and
        B_k, with the shift as one more rank-one term (-shift) 1^T."""
        batch, blocks = self.codes.shape[:2]
        (out_dim, rank, width), in_dim = self.dec_a.shape, self.dec_b.shape[0]
        # decoder rows ordered (r, out) and (r, in), so each product lands in the stacked layout without a transpose
        a_t = (self.codes @ self.dec_a.permute(1, 0, 2).reshape(rank * out_dim, width).T)  # (B, K, r*out)
        a_t = (a_t * self.coef.unsqueeze(-1)).view(batch, blocks * rank, out_dim)            # rows: (A_k c_k)^T
        b_t = (self.codes @ self.dec_b.permute(1, 0, 2).reshape(rank * in_dim, width).T).view(
            batch, blocks * rank, in_dim)                                                    # rows: B_k^T
        a_t = torch.cat([a_t, -self.shift.view(batch, 1, 1).expand(batch, 1, out_dim)], 1)
        b_t = torch.cat([b_t, torch.ones_like(b_t[:, :1])], 1)
        return self.w0 + a_t.transpose(1, 2) @ b_t
