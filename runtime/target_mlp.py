"""The target policy MLP pi in numpy, driven by the theta layout of the manifest, with no per-call allocation."""

from __future__ import annotations

import numpy as np

from hypergoal.theta import ThetaLayout


class TargetMLP:
    """pi(x; theta) for one sample: theta (P,) float32, x (in,) float32 -> (out,) float32.

    Weights are views into theta (row-major (out, in) then bias, layer after layer); SiLU between layers, none
    after the last. All intermediate buffers are allocated once here; the returned array is one of them, so copy
    it if it must outlive the next call. For weights that stay the same over many calls (the G-variant: one theta
    per goal), :meth:`pack` copies theta once into per-layer [W | b]^T matrices (in + 1, out) and :meth:`packed`
    runs on them: one product a layer, the bias taken by a constant 1 at the end of each input.
    """

    def __init__(self, layout: ThetaLayout):
        self.layout = layout
        self._hidden = [np.empty(s.out_dim, np.float32) for s in layout.layers]
        self._scratch = [np.empty(s.out_dim, np.float32) for s in layout.layers]
        # packed form: [W | b]^T (in + 1, out) per layer, and inputs with a trailing 1
        self._packed_w = [np.zeros((s.in_dim + 1, s.out_dim), np.float32) for s in layout.layers]
        self._inputs = [np.ones(s.in_dim + 1, np.float32) for s in layout.layers]
        self._out = np.empty(layout.layers[-1].out_dim, np.float32)
        self._hidden_views = [self._inputs[n + 1][:-1] for n in range(len(layout.layers) - 1)] + [self._out]

    def __call__(self, theta: np.ndarray, x: np.ndarray) -> np.ndarray:
        if theta.shape != (self.layout.size,):
            raise ValueError(f"theta must have shape ({self.layout.size},), got {theta.shape}.")
        with np.errstate(over="ignore"):  # exp(-x) overflows to inf for x < -88: x / inf = -0 is SiLU's value
            return self._forward(theta, x)

    def _forward(self, theta: np.ndarray, x: np.ndarray) -> np.ndarray:
        h = x
        last = len(self.layout.layers) - 1
        for n, s in enumerate(self.layout.layers):
            w = theta[s.weight_offset:s.bias_offset].reshape(s.out_dim, s.in_dim)
            out, tmp = self._hidden[n], self._scratch[n]
            np.matmul(w, h, out=out)
            out += theta[s.bias_offset:s.end]
            if n < last:  # SiLU in place: out / (1 + exp(-out))
                _silu(out, tmp)
            h = out
        return h

    def pack(self, theta: np.ndarray) -> None:
        """Copy theta (P,) into the per-layer [W | b]^T matrices :meth:`packed` runs on."""
        if theta.shape != (self.layout.size,):
            raise ValueError(f"theta must have shape ({self.layout.size},), got {theta.shape}.")
        for s, packed in zip(self.layout.layers, self._packed_w, strict=True):
            packed[:-1] = theta[s.weight_offset:s.bias_offset].reshape(s.out_dim, s.in_dim).T
            packed[-1] = theta[s.bias_offset:s.end]

    def packed(self, x: np.ndarray) -> np.ndarray:
        """pi(x) (out,) with the weights of the last :meth:`pack`, for x (in,) float32."""
        np.copyto(self._inputs[0][:-1], x)
        last = len(self.layout.layers) - 1
        with np.errstate(over="ignore"):
            for n, (packed, h) in enumerate(zip(self._packed_w, self._inputs, strict=True)):
                out = self._hidden_views[n]
                np.dot(h, packed, out=out)
                if n < last:
                    _silu(out, self._scratch[n])
        return self._out


def _silu(x: np.ndarray, scratch: np.ndarray) -> None:
    """x <- x * sigmoid(x) = x / (1 + exp(-x)), in place, with ``scratch`` of x's shape."""
    np.negative(x, out=scratch)
    np.exp(scratch, out=scratch)
    scratch += 1.0
    np.divide(x, scratch, out=x)
