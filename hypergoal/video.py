"""Videos that play in a web browser: VP9 in an MP4 (or WebM) container, written with OpenCV's bundled FFmpeg.

OpenCV's pip wheels carry no H.264 encoder; VP9 plays in Chrome, Firefox, Edge and Safari, in MP4 as in WebM.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

from hypergoal.errors import HypergoalError

#: the codec tag OpenCV is asked for (VP9); the container follows the file's suffix (.mp4 or .webm)
VIDEO_FOURCC = "vp09"


class VideoWriter:
    """Appends RGB frames (H, W, 3) uint8 to a VP9 video at ``fps`` frames per second."""

    def __init__(self, path: Path | str, fps: float, size_wh: tuple[int, int]):
        self.path, self.size_wh = Path(path), size_wh
        self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*VIDEO_FOURCC), float(fps), size_wh)
        if not self._writer.isOpened():
            raise HypergoalError(f"OpenCV cannot write a VP9 video to {self.path}; install opencv-python-headless "
                                 f"from PyPI (its FFmpeg has the VP9 encoder) or drop the video.")

    def write(self, frame_rgb: np.ndarray) -> None:
        self._writer.write(cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        self._writer.release()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_video(path: Path | str, frames_rgb: Iterable[np.ndarray], fps: float, size_wh: tuple[int, int]) -> None:
    """Write RGB frames (H, W, 3) uint8 of size ``size_wh`` (width, height) to ``path`` as VP9."""
    with VideoWriter(path, fps, size_wh) as writer:
        for frame in frames_rgb:
            writer.write(frame)
