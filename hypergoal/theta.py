"""The parameter vector theta of the target policy MLP: its layout and a numpy reference forward pass.

Shared by training (which generates theta), export (which writes the layout into the manifest) and the runtime
(which runs the MLP in numpy). Layer ``l`` maps ``in_l -> out_l``; theta stores, layer after layer, the weight
(out_l, in_l) in row-major order, then the bias (out_l,). Hidden layers use SiLU; the last layer is linear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LayerSlice:
    """Where one layer lives in theta: weight at [weight_offset, weight_offset + out*in), bias after it."""

    in_dim: int
    out_dim: int
    weight_offset: int

    @property
    def bias_offset(self) -> int:
        return self.weight_offset + self.in_dim * self.out_dim

    @property
    def end(self) -> int:
        return self.bias_offset + self.out_dim


@dataclass(frozen=True)
class ThetaLayout:
    """Layer shapes and offsets of a target MLP with dims ``(in, hidden..., out)``."""

    dims: tuple[int, ...]

    @property
    def layers(self) -> tuple[LayerSlice, ...]:
        out, offset = [], 0
        for i, o in zip(self.dims[:-1], self.dims[1:]):
            out.append(LayerSlice(i, o, offset))
            offset += i * o + o
        return tuple(out)

    @property
    def size(self) -> int:
        return self.layers[-1].end

    def to_dict(self) -> dict:
        return {"dims": list(self.dims), "activation": "silu", "size": self.size,
                "layers": [{"in": s.in_dim, "out": s.out_dim, "weight_offset": s.weight_offset,
                            "bias_offset": s.bias_offset} for s in self.layers]}


def silu(x: np.ndarray) -> np.ndarray:
    return x / (1.0 + np.exp(-x))


def mlp_forward(theta: np.ndarray, layout: ThetaLayout, x: np.ndarray) -> np.ndarray:
    """Reference forward pass: theta (P,) or (B, P), x (B, in) -> (B, out). float64-safe, no allocation tricks."""
    theta = np.atleast_2d(theta)
    h = x
    for n, s in enumerate(layout.layers):
        w = theta[:, s.weight_offset:s.bias_offset].reshape(-1, s.out_dim, s.in_dim)
        b = theta[:, s.bias_offset:s.end]
        h = np.einsum("boi,bi->bo", np.broadcast_to(w, (h.shape[0], s.out_dim, s.in_dim)), h) + b
        if n < len(layout.layers) - 1:
            h = silu(h)
    return h
