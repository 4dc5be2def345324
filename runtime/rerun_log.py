"""A run as a Rerun recording (``--rerun FILE.rrd``), written off the control loop's thread.

The loop hands each tick to a :class:`~hypergoal.runtime.ticks.TickRing` (a copy into a preallocated slot, never a
wait: a tick the writer has no room for is counted in ``dropped``); the ring's thread logs it with the Rerun SDK
into a file sink. Every entity is on two timelines: ``tick`` (the control tick, a sequence) and ``wall_time`` (when
the loop read the observation, wall clock). docs/rerun.md lists the entity paths.
"""

from __future__ import annotations

import json
import time
import uuid
from pathlib import Path

import numpy as np

from hypergoal.errors import HypergoalError
from hypergoal.runtime.safety import REASONS
from hypergoal.runtime.ticks import RING_SLOTS, Tick, TickRing

VIZ_EXTRA = "pip install 'hypergoal[viz]'"
APPLICATION_ID = "hypergoal"
TICK_TIMELINE, WALL_TIMELINE = "tick", "wall_time"

#: entity paths, one source for the writer, the docs' table and the tests
CAMERA = "camera/image"
GOAL = "goal/image"
JOINTS_MEASURED, JOINTS_COMMANDED, JOINTS_POLICY = "joints/measured_rad", "joints/commanded_rad", "joints/policy_rad"
GRIPPER_MEASURED, GRIPPER_COMMANDED, GRIPPER_POLICY = "gripper/measured", "gripper/commanded", "gripper/policy"
SAFETY_CHANGED, SAFETY_EVENTS = "safety/changed", "safety/interventions"
LATENT_DISTANCE, LATENT_EPSILON = "latent/distance", "latent/epsilon"
COMPUTE_MS, LATENESS_MS = "timing/compute_ms", "timing/lateness_ms"
RUN_CONFIG, RUN_SUMMARY = "run/config", "run/summary"


def import_rerun():
    """The Rerun SDK, or one sentence naming the extra that brings it."""
    try:
        import rerun
    except ImportError:
        raise HypergoalError(f"--rerun needs the Rerun SDK, which this install lacks; {VIZ_EXTRA}, or drop "
                             f"--rerun.") from None
    return rerun


def check_rerun_path(path: Path | str) -> None:
    """Refuse, before anything moves, a ``--rerun`` that cannot be written: no Rerun SDK, or not an .rrd file."""
    import_rerun()
    if Path(path).suffix != ".rrd":
        raise HypergoalError(f"--rerun {path} should name an .rrd file (Rerun's recording format), e.g. run.rrd.")


def safety_reasons(flags: int) -> list[str]:
    """The ``REASONS`` whose bit is set in ``flags``."""
    return [r for k, r in enumerate(REASONS) if flags >> k & 1]


class RerunLog:
    """One run's Rerun recording at ``path`` (a ``TickSink`` of the control loop).

    ``joint_names`` (J,) name the joint series; ``started_ns`` is the loop's time origin on ``time.monotonic_ns()``
    (the ``time_s`` of each tick counts from it); ``config`` (JSON-able) is logged once as ``run/config``."""

    def __init__(self, path: Path | str, image_shape: tuple[int, int, int], joint_names: list[str],
                 epsilon: float | None, *, started_ns: int, goal_image: np.ndarray | None = None,
                 config: dict | None = None, recording_name: str = "hypergoal-run", slots: int = RING_SLOTS):
        rr = self._rr = import_rerun()
        check_rerun_path(path)
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.epsilon = epsilon
        # wall clock [ns] of the loop's time origin: each tick's wall time is this plus its time_s
        self._wall_origin_ns = time.time_ns() - (time.monotonic_ns() - started_ns)
        self._rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
        self._rec.save(str(self.path))
        self._rec.send_recording_name(recording_name)
        for entity, names in ((JOINTS_MEASURED, joint_names), (JOINTS_COMMANDED, joint_names),
                              (JOINTS_POLICY, joint_names), (SAFETY_CHANGED, list(REASONS))):
            self._rec.log(entity, rr.SeriesLines(names=names), static=True)
        if goal_image is not None:
            self._rec.log(GOAL, rr.Image(goal_image), static=True)
        if config is not None:
            self._rec.log(RUN_CONFIG, rr.TextDocument(json.dumps(config, indent=2, default=str)), static=True)
        self._ring = TickRing(len(joint_names), image_shape, self._write, name="rerun", slots=slots)
        self.record, self.record_hold = self._ring.record, self._ring.record_hold
        self._closed = False

    @property
    def dropped(self) -> int:
        return self._ring.dropped

    @property
    def written(self) -> int:
        return self._ring.written

    def _write(self, tick: Tick) -> None:
        rr, rec = self._rr, self._rec
        rec.set_time(TICK_TIMELINE, sequence=tick.step)
        rec.set_time(WALL_TIMELINE, timestamp=np.datetime64(self._wall_origin_ns + int(tick.time_s * 1e9), "ns"))
        rec.log(SAFETY_CHANGED, rr.Scalars([tick.safety_flags >> k & 1 for k in range(len(REASONS))]))
        if tick.safety_flags:
            rec.log(SAFETY_EVENTS, rr.TextLog(", ".join(safety_reasons(tick.safety_flags)), level="WARN"))
        if tick.hold:
            return
        rec.log(CAMERA, rr.Image(tick.image))
        rec.log(JOINTS_MEASURED, rr.Scalars(tick.joint_pos_rad))
        rec.log(JOINTS_COMMANDED, rr.Scalars(tick.target_rad))
        rec.log(JOINTS_POLICY, rr.Scalars(tick.policy_target_rad))
        rec.log(GRIPPER_MEASURED, rr.Scalars(tick.gripper))
        rec.log(GRIPPER_COMMANDED, rr.Scalars(tick.gripper_cmd))
        rec.log(GRIPPER_POLICY, rr.Scalars(tick.policy_gripper))
        rec.log(LATENT_DISTANCE, rr.Scalars(tick.goal_distance))
        if self.epsilon is not None:
            rec.log(LATENT_EPSILON, rr.Scalars(self.epsilon))
        rec.log(COMPUTE_MS, rr.Scalars(tick.compute_ms))
        rec.log(LATENESS_MS, rr.Scalars(tick.lateness_ms))

    def close(self, summary: dict | None = None) -> None:
        """Log what is queued and ``summary`` (as ``run/summary``), then flush and close the file. Safe twice."""
        if self._closed:
            return
        self._ring.close()
        if summary is not None:
            document = {**summary, "rerun_ticks_written": self.written, "rerun_ticks_dropped": self.dropped}
            self._rec.log(RUN_SUMMARY, self._rr.TextDocument(json.dumps(document, indent=2, default=str)),
                          static=True)
        self._rec.flush()
        self._rec.disconnect()
        self._closed = True
