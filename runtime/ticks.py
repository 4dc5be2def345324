"""The hand-off between the control loop and a telemetry writer (``--record``, ``--rerun``).

The loop copies each tick into a preallocated ring slot (no allocation, no I/O, never a wait) and a writer thread
hands it on; if the writer falls ``slots`` ticks behind, the tick is counted in ``dropped`` instead.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

RING_SLOTS = 256
log = logging.getLogger("hypergoal.runtime.ticks")


@dataclass(frozen=True)
class Tick:
    """One tick as the writer sees it; the arrays are views into the ring, valid while ``write`` runs.

    Joint arrays (J,) [rad]; gripper values in [0, 1]; ``time_s`` since the loop's start; ``safety_flags`` bit k
    set when the filter changed the command for ``safety.REASONS[k]``. A ``hold`` tick had no fresh, plausible
    observation: only ``step``, ``time_s`` and ``safety_flags`` are set and ``image`` is None."""

    step: int
    time_s: float
    hold: bool
    joint_pos_rad: np.ndarray
    gripper: float
    target_rad: np.ndarray
    gripper_cmd: float
    policy_target_rad: np.ndarray
    policy_gripper: float
    goal_distance: float
    compute_ms: float
    lateness_ms: float
    safety_flags: int
    image: np.ndarray | None


class TickRing:
    """Ring of ``slots`` ticks of ``joint_count`` joints and ``image_shape`` (H, W, 3) frames, drained by a thread
    that calls ``write(tick)`` in order. ``record``/``record_hold`` are the control loop's calls (``TickSink``)."""

    def __init__(self, joint_count: int, image_shape: tuple[int, int, int], write: Callable[[Tick], None], *,
                 name: str, slots: int = RING_SLOTS):
        j = self._j = joint_count
        self._write, self._name = write, name
        self._ints = np.zeros((slots, 3), np.int64)  # step, safety flags, hold
        # time_s, joints, gripper, targets, gripper_cmd, policy targets, policy gripper, distance, compute, lateness
        self._floats = np.zeros((slots, 3 * j + 7), np.float64)
        self._frames = np.zeros((slots, *image_shape), np.uint8)
        self._slots, self._next = slots, 0
        self._free = threading.Semaphore(slots)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self.dropped = 0
        self.written = 0
        self.write_errors = 0
        self._thread = threading.Thread(target=self._drain, name=name, daemon=True)
        self._thread.start()

    def _claim(self) -> int | None:
        if not self._free.acquire(blocking=False):
            self.dropped += 1
            return None
        i = self._next
        self._next = (i + 1) % self._slots
        return i

    def record(self, step: int, time_s: float, joint_pos_rad: np.ndarray, gripper: float, target_rad: np.ndarray,
               gripper_cmd: float, policy_target_rad: np.ndarray, policy_gripper: float, goal_distance: float,
               compute_ms: float, lateness_ms: float, safety_flags: int, image: np.ndarray | None) -> None:
        i = self._claim()
        if i is None:
            return
        j, row = self._j, self._floats[i]
        self._ints[i] = (step, safety_flags, 0)
        row[0] = time_s
        row[1:1 + j] = joint_pos_rad
        row[1 + j] = gripper
        row[2 + j:2 + 2 * j] = target_rad
        row[2 + 2 * j] = gripper_cmd
        row[3 + 2 * j:3 + 3 * j] = policy_target_rad
        row[3 + 3 * j] = policy_gripper
        row[4 + 3 * j:] = (goal_distance, compute_ms, lateness_ms)
        if image is not None:
            self._frames[i] = image
        self._queue.put(i)

    def record_hold(self, step: int, time_s: float, safety_flags: int) -> None:
        i = self._claim()
        if i is None:
            return
        self._ints[i] = (step, safety_flags, 1)
        self._floats[i, 0] = time_s
        self._queue.put(i)

    def _tick(self, i: int) -> Tick:
        j, row = self._j, self._floats[i]
        step, flags, hold = (int(v) for v in self._ints[i])
        return Tick(step=step, time_s=float(row[0]), hold=bool(hold), joint_pos_rad=row[1:1 + j],
                    gripper=float(row[1 + j]), target_rad=row[2 + j:2 + 2 * j], gripper_cmd=float(row[2 + 2 * j]),
                    policy_target_rad=row[3 + 2 * j:3 + 3 * j], policy_gripper=float(row[3 + 3 * j]),
                    goal_distance=float(row[4 + 3 * j]), compute_ms=float(row[5 + 3 * j]),
                    lateness_ms=float(row[6 + 3 * j]), safety_flags=flags,
                    image=None if hold else self._frames[i])

    def _drain(self) -> None:
        while True:
            i = self._queue.get()
            if i is None:
                return
            try:
                self._write(self._tick(i))
                self.written += 1
            except Exception:  # a broken writer must not stop the others, nor the loop
                self.write_errors += 1
                if self.write_errors == 1:
                    log.exception("%s: writing a tick failed; later failures are counted", self._name)
            finally:
                self._free.release()

    def close(self) -> None:
        """Write what is queued, then stop the thread. Safe to call twice."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        if self.dropped:
            log.warning("%s: %d ticks dropped (the writer fell %d ticks behind)", self._name, self.dropped,
                        self._slots)
