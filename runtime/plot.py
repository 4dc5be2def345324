"""Latent distance to the goal over time as a PNG (as in the method's figures), drawn with OpenCV only."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

WIDTH_PX, HEIGHT_PX, MARGIN_PX = 720, 360, 56


def plot_distance(distances, epsilon: float | None, control_hz: float, path: Path,
                  title: str = "latent distance to goal", solid: list[bool] | None = None) -> None:
    """Write a line plot of latent distances (one per control tick) with the threshold ``epsilon`` dashed.

    ``distances`` is one series (T,) or a list of series; ``solid`` marks which series are drawn solid (the others
    thin), e.g. the rollouts the simulator called a success.
    """
    one = len(distances) == 0 or np.isscalar(distances[0]) or np.ndim(distances[0]) == 0
    series = [np.asarray(distances, np.float64)] if one else [np.asarray(d, np.float64) for d in distances]
    series = [d[np.isfinite(d)] for d in series]
    solid = solid if solid is not None else [True] * len(series)
    img = np.full((HEIGHT_PX, WIDTH_PX, 3), 255, np.uint8)
    top = max([float(d.max()) for d in series if d.size] + [epsilon or 0.0, 1e-6]) * 1.1
    duration_s = max([len(d) - 1 for d in series] + [1]) / control_hz
    x0, x1, y0, y1 = MARGIN_PX, WIDTH_PX - 16, HEIGHT_PX - MARGIN_PX + 16, 28
    to_px = lambda t, v: (int(x0 + (x1 - x0) * t / duration_s), int(y0 - (y0 - y1) * v / top))  # noqa: E731
    black, grey, red = (0, 0, 0), (170, 170, 170), (40, 40, 220)
    colors = [(200, 90, 20), (40, 160, 40), (160, 60, 160), (20, 140, 200), (120, 120, 20), (90, 90, 90)]
    cv2.line(img, (x0, y0), (x1, y0), black, 1)
    cv2.line(img, (x0, y0), (x0, y1), black, 1)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for k in range(5):
        v = top * k / 4
        y = to_px(0, v)[1]
        cv2.line(img, (x0 - 4, y), (x1, y), grey if k else black, 1)
        cv2.putText(img, f"{v:.2f}", (4, y + 4), font, 0.4, black, 1, cv2.LINE_AA)
    for k in range(6):
        t = duration_s * k / 5
        x = to_px(t, 0)[0]
        cv2.putText(img, f"{t:.1f}", (x - 10, y0 + 18), font, 0.4, black, 1, cv2.LINE_AA)
    cv2.putText(img, "time [s]", (x1 - 60, y0 + 36), font, 0.45, black, 1, cv2.LINE_AA)
    cv2.putText(img, title, (x0, 18), font, 0.5, black, 1, cv2.LINE_AA)
    if epsilon is not None:
        y = to_px(0, epsilon)[1]
        for x in range(x0, x1, 12):
            cv2.line(img, (x, y), (min(x + 6, x1), y), red, 1)
        cv2.putText(img, f"epsilon {epsilon:.2f}", (x1 - 120, y - 6), font, 0.45, red, 1, cv2.LINE_AA)
    for n, d in enumerate(series):
        if d.size:
            pts = np.array([to_px(k / control_hz, v) for k, v in enumerate(d)], np.int32)
            cv2.polylines(img, [pts], False, colors[n % len(colors)], 2 if solid[n] else 1, cv2.LINE_AA)
    cv2.imwrite(str(path), img)
