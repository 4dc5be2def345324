"""Latent distance to the goal over time as a PNG (as in the method's figures), drawn with OpenCV only."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

WIDTH_PX, HEIGHT_PX, MARGIN_PX = 720, 360, 56


def plot_distance(distances: list[float] | np.ndarray, epsilon: float | None, control_hz: float, path: Path,
                  title: str = "latent distance to goal") -> None:
    """Write a line plot of ``distances`` (one per control tick) with the threshold ``epsilon`` dashed."""
    img = np.full((HEIGHT_PX, WIDTH_PX, 3), 255, np.uint8)
    d = np.asarray(distances, np.float64)
    d = d[np.isfinite(d)] if d.size else d
    top = max(float(d.max()) if d.size else 1.0, epsilon or 0.0, 1e-6) * 1.1
    duration_s = max(len(d) - 1, 1) / control_hz
    x0, x1, y0, y1 = MARGIN_PX, WIDTH_PX - 16, HEIGHT_PX - MARGIN_PX + 16, 28
    to_px = lambda t, v: (int(x0 + (x1 - x0) * t / duration_s), int(y0 - (y0 - y1) * v / top))  # noqa: E731
    black, grey, blue, red = (0, 0, 0), (170, 170, 170), (200, 90, 20), (40, 40, 220)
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
    if d.size:
        pts = np.array([to_px(k / control_hz, v) for k, v in enumerate(d)], np.int32)
        cv2.polylines(img, [pts], False, blue, 2, cv2.LINE_AA)
    cv2.imwrite(str(path), img)
