"""SimArm: the simulated Panda tabletop, used in-process by the runtime and as the bridge process's arm."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hypergoal.config import SimConfig, load_sim_config
from hypergoal.perturbations import CameraPerturbation, PhotometricDraw, degrade, draw_photometric
from hypergoal.robot import RobotDescription, load_robot
from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge import randomize as scene_randomization
from hypergoal.sim_bridge.arm_limits import MotionLimiter
from hypergoal.sim_bridge.scene import build_model
from hypergoal.sim_bridge.tasks import Scene, Task, check_difficulty, get_task

#: physics time the scene settles at reset (objects come to rest, the arm reaches home) before the first frame
RESET_SETTLE_S = 0.3
#: second seed component of the camera perturbation stream, so it is independent of the scene drawn from ``seed``
#: (the ``camera_rng_stream`` default; another stream gives another camera draw for the same scene)
CAMERA_RNG_STREAM = 7919


@dataclass(frozen=True)
class Observation:
    """What the arm reports each tick: camera frame (H, W, 3) uint8, joint positions (7,) [rad],
    gripper opening fraction in [0, 1] (1 = open), simulated time [s]."""

    image: np.ndarray
    joint_pos_rad: np.ndarray
    gripper: float
    time_s: float


class SimArm:
    """A position-controlled 7-DoF arm with a parallel gripper on a tabletop with one of the tasks.

    ``reset(task, difficulty, seed)`` builds (once per task) and randomises the scene; ``apply`` sets joint targets
    (through ``limiter``, the arm's own joint range and rate limits) and advances one control period; ``observe``
    renders the front camera. ``randomize``: a level of ``config/randomize.yaml`` drawn per episode from its seed
    (or from ``randomize_seed`` for every episode; lights, table, camera pose; ``sim_bridge/randomize.py``), its
    draw in :attr:`scene_draw`; None: the scene as compiled.
    """

    def __init__(self, *, sim_config: SimConfig | None = None, robot: RobotDescription | None = None,
                 camera_perturbation: CameraPerturbation | None = None, camera_rng_stream: int = CAMERA_RNG_STREAM,
                 randomize: str | None = None, randomize_seed: int | None = None):
        self.cfg = sim_config or load_sim_config()
        self.robot = robot or load_robot("panda")
        self.perturbation = camera_perturbation or CameraPerturbation()
        self._camera_rng_stream = camera_rng_stream
        self.limiter = MotionLimiter(self.robot, self.cfg.substeps * self.cfg.sim_dt_s)
        # per task: model, data, renderer and the camera poses (cam_pos, cam_quat) as compiled, before any jitter
        self._models: dict[str, tuple[mujoco.MjModel, mujoco.MjData, mujoco.Renderer,
                                      tuple[np.ndarray, np.ndarray]]] = {}
        self.task: Task | None = None
        self.scene: Scene | None = None
        self._camera_rng = np.random.default_rng(0)
        self._photometric = PhotometricDraw()
        if randomize is not None:
            scene_randomization.load_level(randomize)  # an unknown level is told here, before any episode
        self.randomize, self.randomize_seed = randomize, randomize_seed
        self.scene_draw: scene_randomization.SceneDraw | None = None

    # -- scene -------------------------------------------------------------------------------------------------
    def reset(self, task: str, difficulty: str, seed: int, *, render: bool = True) -> Observation:
        """Put the arm home, open the gripper and the objects where ``seed`` says; returns the first observation.

        The model of ``task`` is built on its first reset and reused after; ``render=False`` skips the image.
        """
        check_difficulty(difficulty)
        self.task = get_task(task)
        if task not in self._models:
            model = build_model(self.cfg, self.task.add_objects)
            data = mujoco.MjData(model)
            renderer = mujoco.Renderer(model, self.cfg.camera.height_px, self.cfg.camera.width_px)
            self._models[task] = (model, data, renderer, (model.cam_pos.copy(), model.cam_quat.copy()))
        self.model, self.data, self._renderer, self._camera_home = self._models[task]
        scene_randomization.restore(self.model)  # the last episode's draw, before the camera is set again
        self._arm_qadr = np.array([self.model.joint(j).qposadr[0] for j in C.ARM_JOINTS])
        self._finger_qadr = np.array([self.model.joint(j).qposadr[0] for j in C.FINGER_JOINTS])
        self._arm_act = np.array([self.model.actuator(a).id for a in C.ARM_ACTUATORS])
        self._finger_act = np.array([self.model.actuator(a).id for a in C.FINGER_ACTUATORS])
        self._tcp = self.model.site(C.TCP_SITE).id
        self._finger_bodies = {self.model.body(b).id for b in C.FINGER_BODIES}
        self._grasp_geoms = {self.model.geom(g).id for g in self.task.grasp_geoms}

        self.scene = self.task.make_scene(difficulty, seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._arm_qadr] = self.robot.home_rad
        self.data.qpos[self._finger_qadr] = C.FINGER_TRAVEL_M
        self.task.apply(self.model, self.data, self.scene)
        self._set_camera(seed)
        self.scene_draw = (None if self.randomize is None else scene_randomization.episode_draw(
            self.randomize, seed if self.randomize_seed is None else self.randomize_seed))
        if self.scene_draw is not None:
            scene_randomization.apply(self.model, self.scene_draw)
        self.limiter.reset(self.robot.home_rad)
        self._set_ctrl(self.limiter.applied_rad, 1.0)
        mujoco.mj_forward(self.model, self.data)
        for _ in range(int(round(RESET_SETTLE_S / self.cfg.sim_dt_s))):
            mujoco.mj_step(self.model, self.data)
        self.data.time = 0.0
        return self.observe(render=render)

    def _set_camera(self, seed: int) -> None:
        """Draw this episode's camera pose offset and photometric degradations (no change with the default
        perturbation), from the stream (``seed``, ``camera_rng_stream``)."""
        p = self.perturbation
        self._camera_rng = np.random.default_rng([seed, self._camera_rng_stream])
        cam = self.model.camera(self.cfg.camera.name).id
        pos0, quat0 = self._camera_home
        self.model.cam_pos[cam] = pos0[cam] + self._camera_rng.uniform(-p.pose_jitter_m, p.pose_jitter_m, 3)
        axis_angle = self._camera_rng.uniform(-p.pose_jitter_rad, p.pose_jitter_rad, 3)
        dquat = np.zeros(4)
        mujoco.mju_axisAngle2Quat(dquat, axis_angle / (np.linalg.norm(axis_angle) + 1e-12),
                                  float(np.linalg.norm(axis_angle)))
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, dquat, quat0[cam])
        self.model.cam_quat[cam] = quat
        self._photometric = draw_photometric(p, self._camera_rng)

    # -- arm ---------------------------------------------------------------------------------------------------
    def _set_ctrl(self, joint_targets_rad: np.ndarray, gripper: float) -> None:
        self.data.ctrl[self._arm_act] = joint_targets_rad
        self.data.ctrl[self._finger_act] = gripper * C.FINGER_TRAVEL_M

    def apply(self, joint_targets_rad: np.ndarray, gripper: float, *, hold: bool = False) -> tuple[np.ndarray, float]:
        """Command joint targets (7,) [rad] and gripper opening [0, 1], then advance one control period.

        The targets pass :attr:`limiter` (clipped into the robot description's joint range, rate-limited in
        velocity, acceleration and jerk, counted); the opening is clipped to [0, 1]. A command with any non-finite
        value is counted and replaced by a stop (the previous targets and opening). ``hold``: the arm's own stop
        (watchdog, disable, e-stop): the targets (the measured positions) apply at once, clipped into the range,
        and the rate limits start again from rest there. Returns the (joint targets (7,) [rad], gripper opening)
        actually applied.
        """
        self._require_reset()
        targets = np.asarray(joint_targets_rad, dtype=float)
        if targets.shape != self._arm_act.shape:
            raise ValueError(f"joint_targets_rad must have shape {self._arm_act.shape}, got {targets.shape}; "
                             f"pass one target per arm joint.")
        if hold and np.all(np.isfinite(targets)) and np.isfinite(gripper):
            self.limiter.reset(targets)
            self._set_ctrl(self.limiter.applied_rad, float(np.clip(gripper, 0.0, 1.0)))
        elif np.all(np.isfinite(targets)) and np.isfinite(gripper):
            self._set_ctrl(self.limiter.limit(targets), float(np.clip(gripper, 0.0, 1.0)))
        else:
            self._set_ctrl(self.limiter.limit(np.full(targets.shape, np.nan)), self._gripper_ctrl())
        for _ in range(self.cfg.substeps):
            mujoco.mj_step(self.model, self.data)
        return self.data.ctrl[self._arm_act].copy(), self._gripper_ctrl()

    def _gripper_ctrl(self) -> float:
        return float(self.data.ctrl[self._finger_act[0]] / C.FINGER_TRAVEL_M)

    def joint_pos_rad(self) -> np.ndarray:
        """Measured arm joint positions, shape (7,) [rad]."""
        self._require_reset()
        return self.data.qpos[self._arm_qadr].copy()

    def gripper_opening(self) -> float:
        """Measured gripper opening as a fraction in [0, 1] of the full 8 cm (1 = open)."""
        self._require_reset()
        return float(np.sum(self.data.qpos[self._finger_qadr]) / (2 * C.FINGER_TRAVEL_M))

    def observe(self, *, render: bool = True) -> Observation:
        """The current observation; ``render=False`` leaves the image empty (shape (0, 0, 3)) to save time."""
        self._require_reset()
        image = self.render() if render else np.zeros((0, 0, 3), np.uint8)
        return Observation(image, self.joint_pos_rad(), self.gripper_opening(), float(self.data.time))

    def render(self) -> np.ndarray:
        """The front camera frame, (H, W, 3) uint8, with any configured perturbation."""
        self._require_reset()
        self._renderer.update_scene(self.data, self.cfg.camera.name)
        image = self._renderer.render()
        if self.perturbation.degrades_frames:  # the episode's draw, then this frame's noise and JPEG
            image = degrade(image, self.perturbation, self._photometric, self._camera_rng)
        return image

    # -- privileged state ----------------------------------------------------------------------------------------
    def success(self) -> bool:
        """Whether the scene's goal is reached, from simulator state."""
        self._require_reset()
        return self.task.success(self.model, self.data, self.scene)

    def tcp_pos_m(self) -> np.ndarray:
        """World position of the TCP site (between the finger pads), shape (3,) [m]."""
        self._require_reset()
        return self.data.site_xpos[self._tcp].copy()

    def grasped(self) -> bool:
        """True when both fingers touch one of the task's ``grasp_geoms``."""
        self._require_reset()
        touching: set[int] = set()
        for con in self.data.contact[: self.data.ncon]:
            for finger_geom, other in ((con.geom1, con.geom2), (con.geom2, con.geom1)):
                if other in self._grasp_geoms and self.model.geom_bodyid[finger_geom] in self._finger_bodies:
                    touching.add(int(self.model.geom_bodyid[finger_geom]))
        return len(touching) == 2

    def privileged(self) -> dict[str, np.ndarray]:
        """Simulator state for auxiliary supervision: ``eef_pos`` (3,) [m] (the TCP), ``object_pos`` (K, 3) [m]
        (the task's ``keypoint_names``), ``grasp`` (1,) in {0, 1}."""
        self._require_reset()
        return {"eef_pos": self.tcp_pos_m(), "object_pos": self.task.keypoints(self.model, self.data),
                "grasp": np.array([float(self.grasped())])}

    def _require_reset(self) -> None:
        if self.scene is None:
            raise RuntimeError("SimArm.reset(task, difficulty, seed) must be called before using the arm.")

    def close(self) -> None:
        """Free the renderers and the built models; a later :meth:`reset` builds them again."""
        for _, _, renderer, _ in self._models.values():
            renderer.close()
        self._models.clear()

    def __enter__(self) -> SimArm:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
