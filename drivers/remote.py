"""What the arms behind a transport share: the newest state and frame, the arm's flags, e-stop, readiness."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hypergoal.drivers.arm import Arm, ArmError, ArmState, CameraFrame
from hypergoal.drivers.arm_config import ArmConfig, require
from hypergoal.drivers.camera import CameraSource
from hypergoal.wire import SEQ_MODULO, DropCounter, StateFlag, count_log_level

#: wait_ready re-checks its conditions this often [s]; the conditions are set by the transport's threads
READY_POLL_S = 0.005
log = logging.getLogger("hypergoal.drivers")


class RemoteArm(Arm):
    """An arm in another process or on a bus. Subclasses fill ``_state`` and ``_arm_flags`` from their receive
    threads, set ``_camera``, and name their readiness conditions in :meth:`_link_conditions`.

    ``estopped`` is True once this arm sent or saw an e-stop (until :meth:`clear_estop`), or while the arm side
    reports itself e-stopped. ``drops`` counts what arrived malformed and was dropped; ``state_seq_gaps`` counts
    joint states whose sequence number did not follow the previous one (``states_missed``: how many were skipped),
    each logged as it happens.
    """

    #: the arm's state sequence numbers wrap at this (Zenoh header: 2**32; a transport with fewer bits overrides it)
    state_seq_modulo = SEQ_MODULO

    def __init__(self, config: ArmConfig):
        super().__init__(config.robot)
        require(config, "robot_id", "camera", "ready_timeout_s", "query_timeout_s")
        self.config = config
        self.drops = DropCounter()
        self._state: ArmState | None = None
        self._arm_flags = 0
        self._estop_seen = False
        self._camera: CameraSource | None = None
        self._seq = 0
        self._last_state_seq: int | None = None
        self.state_seq_gaps = 0
        self.states_missed = 0

    # -- what subclasses provide ------------------------------------------------------------------------------------
    def _link_conditions(self) -> dict[str, Callable[[], bool]]:
        """Named checks that the arm is alive and a command sent now reaches it (no state or frame needed)."""
        raise NotImplementedError

    def _hint(self) -> str:
        """What to do when the arm does not answer (one clause)."""
        raise NotImplementedError

    # -- received state ---------------------------------------------------------------------------------------------
    def _on_state(self, joints_rad: np.ndarray, gripper: float, seq: int, flags: int, source_stamp_ns: int) -> None:
        if self._last_state_seq is not None:
            step = (seq - self._last_state_seq) % self.state_seq_modulo
            if step != 1:
                self._count_seq_gap(self._last_state_seq, seq, step)
        self._last_state_seq = seq
        joints_rad.setflags(write=False)
        self._arm_flags = flags
        self._state = ArmState(joints_rad, gripper, time.monotonic_ns(), seq, source_stamp_ns)

    def _count_seq_gap(self, last: int, seq: int, step: int) -> None:
        self.state_seq_gaps += 1
        went_back = step == 0 or step > self.state_seq_modulo // 2  # repeated, reordered, or the arm restarted
        if not went_back:
            self.states_missed += step - 1
        log.log(count_log_level(self.state_seq_gaps), "arm %s: joint state sequence %s from %d to %d (%d gaps, %d "
                "states missed so far)", self.config.robot_id, "went back" if went_back else "jumped", last, seq,
                self.state_seq_gaps, self.states_missed)

    def read_state(self) -> ArmState | None:
        return self._state

    def read_image(self) -> CameraFrame | None:
        return None if self._camera is None else self._camera.latest()

    @property
    def estopped(self) -> bool:
        return self._estop_seen or bool(self._arm_flags & StateFlag.ESTOPPED)

    @property
    def arm_estopped(self) -> bool:
        """Whether the arm side's latest state says it is e-stopped (a confirmation of :meth:`estop`)."""
        return bool(self._arm_flags & StateFlag.ESTOPPED)

    @property
    def holding(self) -> bool:
        """Whether the arm side's latest state says it holds position (watchdog, disabled or e-stopped)."""
        return bool(self._arm_flags & StateFlag.HOLDING)

    def control(self, name: str, message: dict[str, Any] | None = None) -> dict[str, Any]:
        """Query ``ctl/<name>`` on the arm and return its JSON reply (each transport implements it)."""
        raise NotImplementedError

    def reset_scene(self, task: str, difficulty: str, seed: int) -> dict[str, Any]:
        """Simulated arms: start a new episode (clears the e-stop); returns the arm's reply."""
        reply = self.control("reset", {"task": task, "difficulty": difficulty, "seed": seed})
        self.clear_estop()
        return reply

    def clear_estop(self) -> None:
        """Forget e-stops this arm sent or saw (after the arm side was reset)."""
        self._estop_seen = False

    def env_success(self) -> bool | None:
        if self._state is None or not self._arm_flags & StateFlag.SIMULATED:
            return None
        return bool(self._arm_flags & StateFlag.SUCCESS)

    # -- readiness --------------------------------------------------------------------------------------------------
    def _wait(self, conditions: dict[str, Callable[[], bool]], timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            missing = [name for name, ok in conditions.items() if not ok()]
            if not missing:
                return
            if time.monotonic() >= deadline:
                raise ArmError(f"arm {self.config.robot_id!r} ({self.config.driver}) was not ready within "
                               f"{timeout_s:g} s (missing: {', '.join(missing)}); {self._hint()}.")
            time.sleep(READY_POLL_S)

    def wait_link(self, timeout_s: float) -> None:
        """Block until the arm is alive and a command or e-stop sent now reaches it; ArmError after ``timeout_s``."""
        self._wait(self._link_conditions(), timeout_s)

    def wait_ready(self, timeout_s: float | None = None) -> None:
        """Block until the arm is alive, commands reach it and a joint state and a camera frame have arrived
        (``timeout_s`` defaults to the config's ``ready_timeout_s``); ArmError after that."""
        conditions = {**self._link_conditions(), "joint state": lambda: self._state is not None,
                      f"camera frame ({self.config.camera.name})": lambda: self.read_image() is not None}
        self._wait(conditions, self.config.ready_timeout_s if timeout_s is None else timeout_s)

    def wait_estop_confirmed(self, timeout_s: float) -> bool:
        """Wait until the arm side reports itself e-stopped; returns whether it did within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while not self.arm_estopped:
            if time.monotonic() >= deadline:
                return False
            time.sleep(READY_POLL_S)
        return True

    # -- commands ---------------------------------------------------------------------------------------------------
    def _check_command(self, joint_targets_rad: np.ndarray, gripper: float) -> tuple[np.ndarray, float]:
        targets = np.asarray(joint_targets_rad, dtype=np.float64)
        if targets.shape != (self.robot.n_joints,):
            raise ValueError(f"joint_targets_rad must have shape ({self.robot.n_joints},), got {targets.shape}; "
                             f"pass one target per joint of {self.robot.name}.")
        self._seq += 1
        return targets, float(gripper)
