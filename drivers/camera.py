"""Camera sources for arms whose frames do not come with the joint stream: a local OpenCV ``VideoCapture``."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from hypergoal.drivers.arm import ArmError, CameraFrame
from hypergoal.drivers.arm_config import CameraSettings

#: after this many failed reads in a row the grab thread waits READ_RETRY_S between tries instead of spinning
READ_FAILURES_BEFORE_BACKOFF = 3
READ_RETRY_S = 0.05


class CameraSource(Protocol):
    """Where an arm's frames come from: ``latest()`` never blocks; ``close()`` is safe to call twice."""

    def latest(self) -> CameraFrame | None: ...

    def close(self) -> None: ...


def _video_capture(device: int | str) -> Any:
    import cv2  # imported only when a real camera is opened

    return cv2.VideoCapture(device)


class OpenCVCamera:
    """A USB/V4L2 camera read by a thread through OpenCV; :meth:`latest` returns the newest frame as (H, W, 3)
    uint8 RGB at the size the camera delivers (the runtime's preprocessing resizes it).

    ``capture_factory(device)`` returns an object with OpenCV's ``VideoCapture`` methods (``isOpened``, ``set``,
    ``read``, ``release``); the default opens the real device.
    """

    def __init__(self, settings: CameraSettings, capture_factory: Callable[[int | str], Any] = _video_capture):
        self.settings = settings
        self._factory = capture_factory
        self._capture: Any = None
        self._frame: CameraFrame | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.read_failures = 0

    def start(self) -> OpenCVCamera:
        """Open the device and start grabbing; ArmError when it cannot be opened."""
        import cv2

        device = self.settings.device
        self._capture = self._factory(device)
        if not self._capture.isOpened():
            self._capture.release()
            raise ArmError(f"camera {self.settings.name!r} (device {device!r}) could not be opened; check "
                           f"camera.device in the arm config and that no other program holds the camera.")
        s = self.settings
        wanted = ((cv2.CAP_PROP_FRAME_WIDTH, s.width_px), (cv2.CAP_PROP_FRAME_HEIGHT, s.height_px),
                  (cv2.CAP_PROP_FPS, s.fps))
        for prop, value in wanted:
            if value is not None:
                self._capture.set(prop, float(value))
        self._thread = threading.Thread(target=self._grab, name=f"camera-{self.settings.name}", daemon=True)
        self._thread.start()
        return self

    def _grab(self) -> None:
        import cv2

        seq, failures = 0, 0
        while not self._stop.is_set():
            ok, bgr = self._capture.read()
            if not ok or bgr is None or bgr.ndim != 3 or bgr.shape[2] != 3:
                self.read_failures += 1
                failures += 1
                if failures >= READ_FAILURES_BEFORE_BACKOFF:
                    self._stop.wait(READ_RETRY_S)
                continue
            failures = 0
            seq += 1
            stamp_ns = time.monotonic_ns()
            rgb = np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
            rgb.setflags(write=False)
            self._frame = CameraFrame(rgb, stamp_ns, seq, stamp_ns)

    def latest(self) -> CameraFrame | None:
        return self._frame

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._capture is not None:
            self._capture.release()
            self._capture = None
