"""The target policy MLP pi in numpy, driven by the theta layout of the manifest, with no per-call allocation."""

from __future__ import annotations

import numpy as np

from hypergoal.theta import ThetaLayout


class TargetMLP:
    """pi(x; theta) for one sample: theta (P,) float32, x (in,) float32 -> (out,) float32.

    Weights are views into theta (row-major (out, in) then bias, layer after layer); SiLU between layers, none
    after the last. All intermediate buffers are allocated once here; the returned array is one of them, so copy
    it if it must outlive the next call.
    """

    def __init__(self, layout: ThetaLayout):
        self.layout = layout
        self._hidden = [np.empty(s.out_dim, np.float32) for s in layout.layers]
        self._scratch = [np.empty(s.out_dim, np.float32) for s in layout.layers]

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
                np.negative(out, out=tmp)
                np.exp(tmp, out=tmp)
                tmp += 1.0
                np.divide(out, tmp, out=out)
            h = out
        return h
