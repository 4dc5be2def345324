"""Scripted experts: Cartesian waypoint plans turned into smooth joint-target trajectories by damped least squares.

A plan is a list of segments. Consecutive :class:`Move` segments with the same gripper command form one path whose
corners are rounded (the hand blends through waypoints and never stops at them: a learned policy copies pauses as
"stay where you are"). The hand only stands still while the gripper closes or opens (:class:`Grip`) and at home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hypergoal.config import ExpertConfig
from hypergoal.robot import RobotDescription
from hypergoal.sim_bridge import constants as C

#: orientation of the TCP pointing straight down at yaw 0 (fingers close along world y)
DOWN = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Move:
    """Move the TCP through ``points_m`` (each (3,) [m]) ending at ``yaw_rad``, holding ``gripper`` (opening 0..1)."""

    points_m: tuple[tuple[float, float, float], ...]
    yaw_rad: float
    gripper: float
    speed_m_s: float | None = None


@dataclass(frozen=True)
class Grip:
    """Hold the hand still and command the gripper opening ``gripper`` (0 closed, 1 open)."""

    gripper: float


@dataclass(frozen=True)
class GoHome:
    """Joint-space move back to the home pose, then hold it so the last frame is at rest."""


def nearest_equivalent_yaw(yaw_rad: float, symmetry_rad: float, reference_rad: float = 0.0) -> float:
    """The yaw equivalent to ``yaw_rad`` under a ``symmetry_rad`` rotation symmetry that is closest to the reference."""
    return yaw_rad - symmetry_rad * round((yaw_rad - reference_rad) / symmetry_rad)


class TcpIK:
    """Damped-least-squares inverse kinematics of the TCP site on a private copy of the model's data."""

    def __init__(self, model: mujoco.MjModel, home_rad: np.ndarray, damping: float, iterations: int):
        self.model = model
        self.data = mujoco.MjData(model)
        self.site = model.site(C.TCP_SITE).id
        self.dofs = np.array([model.joint(j).dofadr[0] for j in C.ARM_JOINTS])
        self.qadr = np.array([model.joint(j).qposadr[0] for j in C.ARM_JOINTS])
        self.lower = model.jnt_range[[model.joint(j).id for j in C.ARM_JOINTS], 0]
        self.upper = model.jnt_range[[model.joint(j).id for j in C.ARM_JOINTS], 1]
        self.home = np.asarray(home_rad, dtype=float)
        self.damping = damping
        self.iterations = iterations
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def forward(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """TCP position (3,) [m] and rotation matrix (3, 3) at arm joint positions ``q_rad`` (7,)."""
        self.data.qpos[self.qadr] = q_rad
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.site].copy(), self.data.site_xmat[self.site].reshape(3, 3).copy()

    def solve(self, q_seed_rad: np.ndarray, pos_m: np.ndarray, yaw_rad: float) -> np.ndarray:
        """Joint positions (7,) [rad] that put the TCP at ``pos_m`` pointing down with ``yaw_rad``."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        rot_des = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ DOWN
        quat_des, quat_cur, quat_err = np.zeros(4), np.zeros(4), np.zeros(4)
        mujoco.mju_mat2Quat(quat_des, rot_des.flatten())
        q = np.array(q_seed_rad, dtype=float)
        for _ in range(self.iterations):
            pos, rot = self.forward(q)
            mujoco.mj_comPos(self.model, self.data)
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.site)
            mujoco.mju_mat2Quat(quat_cur, rot.flatten())
            mujoco.mju_negQuat(quat_err, quat_cur)
            mujoco.mju_mulQuat(quat_err, quat_des, quat_err)
            rot_err = np.zeros(3)
            mujoco.mju_quat2Vel(rot_err, quat_err, 1.0)
            err = np.concatenate([pos_m - pos, rot_err])
            jac = np.vstack([self._jacp[:, self.dofs], self._jacr[:, self.dofs]])
            jjt = jac @ jac.T + (self.damping ** 2) * np.eye(6)
            dq = jac.T @ np.linalg.solve(jjt, err)
            null = np.eye(7) - np.linalg.pinv(jac) @ jac
            dq += null @ (0.1 * (self.home - q))
            q = np.clip(q + dq, self.lower, self.upper)
        return q


def _smooth_path(points: np.ndarray, blend_radius_m: float, step_m: float = 0.002) -> np.ndarray:
    """Resample a polyline (n, 3) every ``step_m`` and round its corners over ``blend_radius_m``; ends stay fixed."""
    dense = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step_m)))
        dense.extend(a + (b - a) * (i / n) for i in range(1, n + 1))
    path = np.array(dense)
    half = int(blend_radius_m / step_m)
    if half < 1 or len(path) < 3:
        return path
    # Odd reflection about each end keeps straight lines straight and the end points exact.
    head = 2 * path[0] - path[half:0:-1]
    tail = 2 * path[-1] - path[-2:-half - 2:-1]
    padded = np.concatenate([head, path, tail])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(3)], axis=1)


def _trapezoid(length_m: float, speed: float, accel: float, dt: float) -> np.ndarray:
    """Arc-length samples [m] every ``dt`` of a rest-to-rest move with bounded speed and acceleration."""
    if length_m < 1e-9:
        return np.zeros(1)
    t_acc = speed / accel
    if accel * t_acc ** 2 > length_m:  # triangular profile
        t_acc = math.sqrt(length_m / accel)
        speed = accel * t_acc
    t_total = 2 * t_acc + (length_m - accel * t_acc ** 2) / speed
    t = np.arange(1, int(math.ceil(t_total / dt)) + 1) * dt
    t = np.minimum(t, t_total)
    s = np.where(t < t_acc, 0.5 * accel * t ** 2,
                 np.where(t > t_total - t_acc, length_m - 0.5 * accel * (t_total - t) ** 2,
                          0.5 * accel * t_acc ** 2 + speed * (t - t_acc)))
    return np.clip(s, 0.0, length_m)


class ExpertTrajectory:
    """Expands a plan into per-tick actions: (T, 8) = 7 absolute joint targets [rad] + gripper opening [0, 1]."""

    def __init__(self, model: mujoco.MjModel, robot: RobotDescription, cfg: ExpertConfig, control_dt_s: float):
        self.ik = TcpIK(model, robot.home_rad, cfg.ik_damping, cfg.ik_iterations)
        self.home = np.asarray(robot.home_rad, dtype=float)
        self.cfg = cfg
        self.dt = control_dt_s

    def expand(self, plan: list, q_start_rad: np.ndarray, gripper_start: float) -> np.ndarray:
        q = np.array(q_start_rad, dtype=float)
        pos, rot = self.ik.forward(q)
        yaw = math.atan2(rot[1, 0], rot[0, 0])
        gripper = gripper_start
        actions: list[np.ndarray] = []
        i = 0
        while i < len(plan):
            seg = plan[i]
            if isinstance(seg, Move):
                chain = [seg]
                while i + 1 < len(plan) and isinstance(plan[i + 1], Move) and plan[i + 1].gripper == seg.gripper:
                    i += 1
                    chain.append(plan[i])
                q, pos, yaw = self._move(chain, q, pos, yaw, actions)
                gripper = chain[-1].gripper
            elif isinstance(seg, Grip):
                gripper = seg.gripper
                ticks = int(round(self.cfg.grasp_dwell_s / self.dt))
                actions.extend(np.append(q, gripper) for _ in range(ticks))
            elif isinstance(seg, GoHome):
                q = self._go_home(q, gripper, actions)
                pos, rot = self.ik.forward(q)
                yaw = math.atan2(rot[1, 0], rot[0, 0])
            else:
                raise TypeError(f"unknown plan segment {seg!r}")
            i += 1
        return np.array(actions)

    def _move(self, chain: list[Move], q: np.ndarray, pos: np.ndarray, yaw0: float,
              actions: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, float]:
        points = np.array([pos] + [p for m in chain for p in m.points_m], dtype=float)
        path = _smooth_path(points, self.cfg.blend_radius_m)
        seg_len = np.linalg.norm(np.diff(path, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg_len)])
        speed = chain[0].speed_m_s or self.cfg.speed_m_s
        yaw1 = chain[-1].yaw_rad
        for s in _trapezoid(arc[-1], speed, self.cfg.accel_m_s2, self.dt):
            target = np.array([np.interp(s, arc, path[:, k]) for k in range(3)])
            frac = s / arc[-1] if arc[-1] > 0 else 1.0
            q = self.ik.solve(q, target, yaw0 + (yaw1 - yaw0) * frac)
            actions.append(np.append(q, chain[-1].gripper))
        return q, path[-1], yaw1

    def _go_home(self, q: np.ndarray, gripper: float, actions: list[np.ndarray]) -> np.ndarray:
        delta = self.home - q
        duration = max(1.0, float(np.max(np.abs(delta))) / 0.8)
        n = int(math.ceil(duration / self.dt))
        for k in range(1, n + 1):
            u = k / n
            actions.append(np.append(q + delta * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5), gripper))
        actions.extend(np.append(self.home, gripper) for _ in range(int(round(self.cfg.settle_s / self.dt))))
        return self.home.copy()
