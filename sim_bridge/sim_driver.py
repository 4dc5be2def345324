"""The in-process simulated arm behind the :class:`~hypergoal.drivers.arm.Arm` interface (``--robot sim``).

Each ``send`` applies the command and advances the simulation one control period, then renders the next frame,
so the arm is in lockstep with its caller: the control loop runs it as fast as it answers (``realtime=False``,
used by evaluation) or paces it to the wall clock like a real arm (``realtime=True``, the default of hypergoal-run).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from hypergoal.config import load_sim_config
from hypergoal.drivers.arm import Arm, ArmError, ArmState, CameraFrame, SentCommand
from hypergoal.perturbations import CameraPerturbation
from hypergoal.robot import RobotDescription, load_robot
from hypergoal.sim_bridge.sim_arm import SimArm


class InProcessSimArm(Arm):
    """SimArm on the scene (task, difficulty, seed); ``control_hz`` sets the simulated control period."""

    def __init__(self, task: str, difficulty: str, seed: int, *, robot: RobotDescription | None = None,
                 control_hz: float | None = None, realtime: bool = True,
                 camera_perturbation: CameraPerturbation | None = None, sim: SimArm | None = None):
        super().__init__(robot or load_robot("panda"))
        self.task, self.difficulty, self.seed = task, difficulty, seed
        cfg = load_sim_config()
        self._sim_cfg = replace(cfg, control_hz=control_hz) if control_hz else cfg
        self.lockstep = not realtime
        self._perturbation = camera_perturbation
        self._sim = sim
        self._owns_sim = sim is None
        self._state: ArmState | None = None
        self._frame: CameraFrame | None = None
        self._seq = 0
        self._estopped = False

    def connect(self) -> None:
        if self._sim is None:
            self._sim = SimArm(sim_config=self._sim_cfg, robot=self.robot, camera_perturbation=self._perturbation)
        try:
            obs = self._sim.reset(self.task, self.difficulty, self.seed)
        except (KeyError, ValueError) as err:
            raise ArmError(f"the simulated scene {self.task} {self.difficulty} seed {self.seed} cannot be built "
                           f"({err}); check the task and difficulty.") from err
        self._publish(obs)

    def _publish(self, obs) -> None:
        now = time.monotonic_ns()
        self._state = ArmState(obs.joint_pos_rad, obs.gripper, now, self._seq)
        self._frame = CameraFrame(obs.image, now, self._seq)

    def wait_ready(self, timeout_s: float) -> None:
        if self._state is None:
            raise ArmError("the simulated arm is not connected; call connect() first.")

    def read_state(self) -> ArmState | None:
        return self._state

    def read_image(self) -> CameraFrame | None:
        return self._frame

    def send(self, joint_targets_rad: np.ndarray, gripper: float) -> SentCommand:
        self._seq += 1
        if self._estopped:  # e-stopped: hold the current position whatever is commanded
            joint_targets_rad, gripper = self._sim.joint_pos_rad(), self._sim.gripper_opening()
        applied, applied_gripper = self._sim.apply(joint_targets_rad, gripper)
        self._publish(self._sim.observe())
        return SentCommand(applied, applied_gripper, self._seq)

    def estop(self) -> None:
        self._estopped = True

    @property
    def estopped(self) -> bool:
        return self._estopped

    def env_success(self) -> bool | None:
        return None if self._sim is None else bool(self._sim.success())

    @property
    def sim(self) -> SimArm | None:
        return self._sim

    def close(self) -> None:
        if self._sim is not None and self._owns_sim:
            self._sim.close()
        self._sim = None if self._owns_sim else self._sim
