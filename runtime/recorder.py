"""Recording of a run (``--record DIR``), written as it goes so a crash loses at most the last step.

The control loop copies each step into a preallocated ring slot (``ticks.TickRing``: no allocation, no I/O in the
loop); a writer thread appends it to ``steps.csv`` and the camera frame to ``frames.u8`` (raw (H, W, 3) uint8
frames, one after another) and flushes both. ``close()`` then adds ``goal_distance.png`` (latent distance to the
goal over time, with epsilon) and ``camera.mp4`` (VP9, plays in a web browser). Ticks that held for want of a fresh
observation have no row (they are counted in the run's ``safety.stale_observation``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hypergoal.runtime.plot import plot_distance
from hypergoal.runtime.ticks import RING_SLOTS, Tick, TickRing
from hypergoal.video import write_video


class Recorder:
    """Per-step telemetry of one run, a ``TickSink`` of the control loop. ``record`` never blocks: if the writer
    falls ``RING_SLOTS`` steps behind, the step is counted in ``dropped`` instead."""

    def __init__(self, folder: Path | str, image_shape: tuple[int, int, int], joint_names: list[str],
                 epsilon: float | None, control_hz: float):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.epsilon, self.control_hz = epsilon, control_hz
        self.distances: list[float] = []
        cols = (["step", "time_s"] + [f"joint_pos_rad_{n}" for n in joint_names] + ["gripper"]
                + [f"target_rad_{n}" for n in joint_names] + ["gripper_cmd"]
                + [f"policy_target_rad_{n}" for n in joint_names] + ["policy_gripper"]
                + ["goal_distance", "compute_ms", "lateness_ms", "safety_flags"])
        self._csv = open(self.folder / "steps.csv", "w", buffering=1 << 16)
        self._csv.write(",".join(cols) + "\n")
        self._csv.flush()
        self._raw = open(self.folder / "frames.u8", "wb")
        self._image_shape = image_shape
        self._ring = TickRing(len(joint_names), image_shape, self._write, name="recorder", slots=RING_SLOTS)
        self.record, self.record_hold = self._ring.record, self._ring.record_hold

    @property
    def dropped(self) -> int:
        return self._ring.dropped

    @property
    def steps_written(self) -> int:
        return len(self.distances)

    def _write(self, tick: Tick) -> None:
        if tick.hold:
            return
        values = [tick.time_s, *tick.joint_pos_rad, tick.gripper, *tick.target_rad, tick.gripper_cmd,
                  *tick.policy_target_rad, tick.policy_gripper, tick.goal_distance, tick.compute_ms,
                  tick.lateness_ms]
        self._csv.write(",".join([str(tick.step), *(f"{v:.9g}" for v in values), str(tick.safety_flags)]) + "\n")
        self._csv.flush()
        self._raw.write(tick.image.tobytes())
        self._raw.flush()
        self.distances.append(tick.goal_distance)

    def close(self, summary: dict | None = None) -> None:
        """Finish writing, then add the distance plot, the MP4 and ``summary.json``. Safe to call twice."""
        self._ring.close()
        if self._csv.closed:
            return
        self._csv.close()
        self._raw.close()
        plot_distance(self.distances, self.epsilon, self.control_hz, self.folder / "goal_distance.png")
        self._write_video()
        if summary is not None:
            (self.folder / "summary.json").write_text(json.dumps({**summary, "recorded_steps": self.steps_written,
                                                                  "dropped_steps": self.dropped}, indent=2))

    def _write_video(self) -> None:
        h, w, _ = self._image_shape
        frames = np.fromfile(self.folder / "frames.u8", np.uint8)
        count = frames.size // (h * w * 3)
        if count == 0:
            return
        frames = frames[: count * h * w * 3].reshape(count, h, w, 3)
        write_video(self.folder / "camera.mp4", frames, self.control_hz, (w, h))


def read_steps(folder: Path | str) -> dict[str, np.ndarray]:
    """``steps.csv`` of a recording as columns (float arrays), e.g. for plots and tests."""
    path = Path(folder) / "steps.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:] if line.count(",") == len(header) - 1]
    data = np.array(rows, dtype=np.float64).reshape(len(rows), len(header))
    return {name: data[:, k] for k, name in enumerate(header)}
