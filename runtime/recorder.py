"""Recording of a run (``--record DIR``), written as it goes so a crash loses at most the last step.

The control loop copies each step into a preallocated ring slot (no allocation, no I/O in the loop); a writer
thread appends it to ``steps.csv`` and the camera frame to ``frames.u8`` (raw (H, W, 3) uint8 frames, one after
another) and flushes both. ``close()`` then adds ``goal_distance.png`` (latent distance to the goal over time, with
epsilon) and ``camera.mp4``.
"""

from __future__ import annotations

import json
import queue
import threading
from pathlib import Path

import cv2
import numpy as np

from hypergoal.runtime.plot import plot_distance

RING_SLOTS = 256


class Recorder:
    """Per-step telemetry of one run. ``record`` never blocks: if the writer falls ``RING_SLOTS`` steps behind,
    the step is counted in ``dropped`` instead."""

    def __init__(self, folder: Path | str, image_shape: tuple[int, int, int], joint_names: list[str],
                 epsilon: float | None, control_hz: float):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.epsilon, self.control_hz = epsilon, control_hz
        j = len(joint_names)
        self._ints = np.zeros((RING_SLOTS, 1), np.int64)
        # per slot: time_s, joints (J), gripper, targets (J), gripper_cmd, policy targets (J), policy gripper,
        # goal distance, compute_ms, lateness_ms, safety flag bits
        self._floats = np.zeros((RING_SLOTS, 3 * j + 8), np.float64)
        self._frames = np.zeros((RING_SLOTS, *image_shape), np.uint8)
        self._j = j
        self._slot = 0
        self._free = threading.Semaphore(RING_SLOTS)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self.dropped = 0
        self.steps_written = 0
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
        self._thread = threading.Thread(target=self._write_loop, name="recorder", daemon=True)
        self._thread.start()

    def record(self, step: int, time_s: float, joint_pos_rad: np.ndarray, gripper: float, target_rad: np.ndarray,
               gripper_cmd: float, policy_target_rad: np.ndarray, policy_gripper: float, goal_distance: float,
               compute_ms: float, lateness_ms: float, safety_flags: int, image: np.ndarray | None) -> None:
        if not self._free.acquire(blocking=False):
            self.dropped += 1
            return
        i, j = self._slot, self._j
        self._slot = (i + 1) % RING_SLOTS
        self._ints[i, 0] = step
        row = self._floats[i]
        row[0] = time_s
        row[1:1 + j] = joint_pos_rad
        row[1 + j] = gripper
        row[2 + j:2 + 2 * j] = target_rad
        row[2 + 2 * j] = gripper_cmd
        row[3 + 2 * j:3 + 3 * j] = policy_target_rad
        row[3 + 3 * j] = policy_gripper
        row[4 + 3 * j:] = (goal_distance, compute_ms, lateness_ms, safety_flags)
        if image is not None:
            self._frames[i] = image
        self._queue.put(i)

    def _write_loop(self) -> None:
        while True:
            i = self._queue.get()
            if i is None:
                return
            row = self._floats[i]
            values = [str(int(self._ints[i, 0]))] + [f"{v:.9g}" for v in row[:-1]] + [str(int(row[-1]))]
            self._csv.write(",".join(values) + "\n")
            self._csv.flush()
            self._raw.write(self._frames[i].tobytes())
            self._raw.flush()
            self.distances.append(float(row[4 + 3 * self._j]))
            self.steps_written += 1
            self._free.release()

    def close(self, summary: dict | None = None) -> None:
        """Finish writing, then add the distance plot, the MP4 and ``summary.json``. Safe to call twice."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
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
        writer = cv2.VideoWriter(str(self.folder / "camera.mp4"), cv2.VideoWriter_fourcc(*"mp4v"),
                                 float(self.control_hz), (w, h))
        for frame in frames:
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        writer.release()


def read_steps(folder: Path | str) -> dict[str, np.ndarray]:
    """``steps.csv`` of a recording as columns (float arrays), e.g. for plots and tests."""
    path = Path(folder) / "steps.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:] if line.count(",") == len(header) - 1]
    data = np.array(rows, dtype=np.float64).reshape(len(rows), len(header))
    return {name: data[:, k] for k, name in enumerate(header)}
