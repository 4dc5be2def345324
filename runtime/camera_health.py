"""The camera health monitor of hypergoal-run (``--camera-check off|warn|strict``): is the live camera still
showing frames like those the model was trained on?

Checked on every frame of the run's first ticks and then one frame a second (``camera_check`` of
config/runtime.yaml), against the bundle manifest's ``camera`` section (``hypergoal.frame_stats``):

- ``dark``: a channel mean below the accepted range by more than ``brightness_tolerance`` (a fraction of the low);
- ``overexposed``: a channel mean above the accepted range by more than that, or more saturated pixels than the
  accepted high + ``saturated_tolerance``;
- ``blurred``: sharpness (the Laplacian's variance over the squared mean grey level) below the accepted low by
  more than ``sharpness_tolerance`` (a fraction of the low), on a frame that is not overexposed (clipping flattens
  detail, so a blown-out frame would read as blurred too);

and on every new frame (a new stamp; the same frame read again is not counted):

- ``frozen``: new frames with the same bytes for ``frozen_s`` and at least ``frozen_frames_min`` frames (and more
  than the longest run of identical frames of the training camera), while a measured joint moved more than
  ``frozen_motion_rad`` since the run began (a still arm in a still simulated scene renders the same bytes; a moving
  arm in front of a working camera never does). Each frame costs a CRC-32 over
  :data:`SAMPLED_ROWS` evenly spaced rows (a few hundred bytes per row, no copy); when those repeat, the whole frame
  is hashed at the start and at the end of the run to confirm.

A bundle without a ``camera`` section (exported before it) gets the frozen check only, and the monitor says so once.
``warn``: one log line when a condition starts and one when it clears, counted in the run's summary; ``strict``:
the loop holds the arm and stops (exit 4) with one sentence naming the condition and the measured value against the
accepted range.
"""

from __future__ import annotations

import logging
import math
import zlib

import numpy as np

from hypergoal.config import CameraCheckSettings
from hypergoal.digests import BundleError
from hypergoal.frame_stats import CHANNELS, FrameMeter, frame_digest

MODES = ("off", "warn", "strict")
CONDITIONS = ("dark", "overexposed", "blurred", "frozen")
#: rows of the frame the per-frame frozen check hashes
SAMPLED_ROWS = 8
log = logging.getLogger("hypergoal.runtime")


class CameraHealth:
    """The monitor of one run at ``rate_hz`` on frames of ``image_shape`` (H, W, 3): ``stats`` is the manifest's
    ``camera`` section (``hypergoal.manifest.CameraStats``) or None, ``mode`` warn or strict.

    :meth:`observe` is called on every tick that has a fresh frame; ``counts`` (condition -> times it started),
    ``active`` (the conditions now on) and :meth:`summary` say what it saw."""

    def __init__(self, stats, mode: str, rate_hz: float, settings: CameraCheckSettings,
                 image_shape: tuple[int, int, int]):
        if mode not in ("warn", "strict"):
            raise ValueError(f"mode must be warn or strict, got {mode!r}")
        self.stats, self.mode, self.settings, self.rate_hz = stats, mode, settings, rate_hz
        height, width = image_shape[:2]
        if stats is not None and (stats.height_px, stats.width_px) != (height, width):
            raise BundleError(f"the bundle's camera statistics are of {stats.height_px}x{stats.width_px} frames but "
                              f"it takes {height}x{width} frames; re-export it or add the statistics again with "
                              f"python -m hypergoal.export.upgrade --camera-frames.")
        self.first_ticks = settings.first_ticks
        self.period_ticks = max(1, int(round(settings.period_s * rate_hz)))
        seen_run = 1 if stats is None else stats.frame_change.identical_run_max_frames
        self.frozen_frames = max(settings.frozen_frames_min, int(math.ceil(settings.frozen_s * rate_hz)), seen_run + 1)
        self.frozen_motion_rad = settings.frozen_motion_rad
        self._run_joints: np.ndarray | None = None
        self.counts = {c: 0 for c in CONDITIONS}
        self.active: set[str] = set()
        self.checks = 0
        self._next_check = 0
        self._meter = FrameMeter()
        self._values = np.zeros(8)
        row_bytes = width * 3
        self._rows = [(r * row_bytes, (r + 1) * row_bytes)
                      for r in np.linspace(0, height - 1, min(SAMPLED_ROWS, height)).round().astype(int)]
        self._stamp_ns: int | None = None
        self._digest: int | None = None
        self._run = 1
        self._run_digest: int | None = None
        if stats is not None:
            a, tol = stats.accepted, settings.brightness_tolerance
            self._mean_low = np.array(a.channel_mean.low) * (1 - tol)
            self._mean_high = np.minimum(np.array(a.channel_mean.high) * (1 + tol), 255.0)
            self._saturated_high = a.saturated_fraction.high + settings.saturated_tolerance
            self._sharpness_low = a.sharpness.low * (1 - settings.sharpness_tolerance)
        else:
            log.warning("camera check: the bundle has no camera statistics (exported before them); only a frozen "
                        "camera is detected (add them with python -m hypergoal.export.upgrade --camera-frames)")

    # -- per tick ------------------------------------------------------------------------------------------------------
    def observe(self, step: int, image: np.ndarray, stamp_ns: int,
                joint_pos_rad: np.ndarray | None = None) -> str | None:
        """Check the tick's frame (H, W, 3) uint8 taken at ``stamp_ns``, with the arm's measured joints (J,) [rad] at
        that tick (None: not known, every repeat counts); returns, in strict mode, the sentence to stop with when a
        condition starts, else None."""
        problem = None
        if stamp_ns != self._stamp_ns:  # a new frame
            self._stamp_ns = stamp_ns
            problem = self._frozen(image, joint_pos_rad)
        if self.stats is not None and (step < self.first_ticks or step >= self._next_check):
            self._next_check = step + self.period_ticks
            problem = self._check(image) or problem
        return problem

    def _frozen(self, image: np.ndarray, joint_pos_rad: np.ndarray | None) -> str | None:
        flat = image.reshape(-1)
        digest = 0
        for start, stop in self._rows:
            digest = zlib.crc32(flat[start:stop], digest)
        if digest != self._digest:
            self._digest, self._run, self._run_digest = digest, 1, None
            self._run_joints = None if joint_pos_rad is None else np.array(joint_pos_rad, dtype=np.float64)
            return self._set("frozen", False, str)
        self._run += 1
        if self._run_digest is None:
            self._run_digest = frame_digest(image)
        if self._run >= self.frozen_frames and "frozen" not in self.active:
            if not self._moved_since_run_start(joint_pos_rad):
                return None  # a still arm in a still scene: the simulator renders it byte for byte
            if frame_digest(image) != self._run_digest:  # the sampled rows repeat but the frame changed elsewhere
                self._run, self._run_digest = 1, frame_digest(image)
                return None
            return self._set("frozen", True, lambda: f"the camera is frozen: {self._run} new frames in a row "
                                                     f"({self._run / self.rate_hz:.2f} s) carry the same bytes")
        return None

    def _moved_since_run_start(self, joint_pos_rad: np.ndarray | None) -> bool:
        """Whether a measured joint moved more than ``frozen_motion_rad`` since the run of repeated frames began
        (True when the joints are not known)."""
        if joint_pos_rad is None or self._run_joints is None:
            return True
        return float(np.max(np.abs(np.asarray(joint_pos_rad) - self._run_joints))) > self.frozen_motion_rad

    def _check(self, image: np.ndarray) -> str | None:
        self.checks += 1
        v = self._meter.measure(image, self._values)
        means = v[0:3]
        dark = bool((means < self._mean_low).any())
        saturated = bool(v[7] > self._saturated_high)
        overexposed = saturated or bool((means > self._mean_high).any())
        blurred = bool(v[6] < self._sharpness_low) and not overexposed
        problem = self._set("dark", dark, lambda: self._dark_sentence(v))
        problem = self._set("overexposed", overexposed, lambda: self._bright_sentence(v, saturated)) or problem
        return self._set("blurred", blurred, lambda: self._blur_sentence(v)) or problem

    def _dark_sentence(self, v: np.ndarray) -> str:
        a, k = self.stats.accepted.channel_mean, int(np.argmax(self._mean_low - v[0:3]))
        return (f"the camera frame is too dark: its {CHANNELS[k]} mean {v[k]:.1f} is below the "
                f"{self._mean_low[k]:.1f} allowed (the training frames' accepted range {a.low[k]:.1f}-"
                f"{a.high[k]:.1f} less {self.settings.brightness_tolerance:.0%})")

    def _bright_sentence(self, v: np.ndarray, saturated: bool) -> str:
        a = self.stats.accepted
        if saturated:
            return (f"the camera frame is overexposed: {v[7]:.1%} of its pixels are saturated, above the "
                    f"{self._saturated_high:.1%} allowed (the training frames' accepted "
                    f"{a.saturated_fraction.high:.1%} plus {self.settings.saturated_tolerance:.2f})")
        k = int(np.argmax(v[0:3] - self._mean_high))
        return (f"the camera frame is overexposed: its {CHANNELS[k]} mean {v[k]:.1f} is above the "
                f"{self._mean_high[k]:.1f} allowed (the training frames' accepted range "
                f"{a.channel_mean.low[k]:.1f}-{a.channel_mean.high[k]:.1f} plus "
                f"{self.settings.brightness_tolerance:.0%})")

    def _blur_sentence(self, v: np.ndarray) -> str:
        return (f"the camera frame is blurred: its sharpness {v[6]:.4f} is below the {self._sharpness_low:.4f} "
                f"allowed (the training frames' accepted low {self.stats.accepted.sharpness.low:.4f} less "
                f"{self.settings.sharpness_tolerance:.0%})")

    def _set(self, condition: str, on: bool, sentence) -> str | None:
        """Note ``condition`` on or off; logs and counts a change; returns the sentence (``sentence()``) in strict
        mode when it starts."""
        if on == (condition in self.active):
            return None
        if on:
            self.active.add(condition)
            self.counts[condition] += 1
            if self.mode == "strict":
                return sentence()
            log.warning("camera check: %s; the model may not act on such frames as it was trained to", sentence())
        else:
            self.active.discard(condition)
            log.warning("camera check: %s cleared", condition)
        return None

    def summary(self) -> dict:
        """What the run's summary carries: the mode, conditions started (counts), those on at the end, checks."""
        return {"mode": self.mode, "statistics": self.stats is not None, "warnings": dict(self.counts),
                "active": sorted(self.active), "checks": self.checks}
