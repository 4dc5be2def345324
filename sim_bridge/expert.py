"""Scripted experts: Cartesian waypoint plans turned into smooth joint-target trajectories by damped least squares.

A plan is a list of segments. Consecutive :class:`Move` segments with the same gripper command form one path whose
corners are rounded (the hand blends through waypoints and never stops at them: a learned policy copies pauses as
"stay where you are"). The hand only stands still while the gripper closes or opens (:class:`Grip`) and at home.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np

from hypergoal.config import ExpertConfig
from hypergoal.sim_bridge import constants as C

#: orientation of the TCP pointing straight down at yaw 0 (fingers close along world y)
DOWN = np.diag([1.0, -1.0, -1.0])
#: per-iteration gain of the IK's null-space pull toward the home pose (keeps the redundant joint near home)
NULLSPACE_GAIN = 0.1
#: spacing of the resampled waypoint path [m]
PATH_STEP_M = 0.002
#: :class:`GoHome` moves along a minimum-jerk profile that takes the largest joint offset at this mean speed
#: [rad/s], and lasts at least HOME_MIN_S [s]
HOME_MEAN_SPEED_RAD_S = 0.8
HOME_MIN_S = 1.0


@dataclass(frozen=True)
class Move:
    """Move the TCP through ``points_m`` (each (3,) [m]) ending at ``yaw_rad``, holding ``gripper`` (opening 0..1).

    ``speed_m_s`` None means the config's ``speed_m_s``. With ``relative`` the points are offsets from where the
    hand is when the move starts (a relative move is never merged into the path of the moves before it).
    ``grasp`` marks the descent onto an object about to be grasped (its last point is where the fingers close):
    the move an :class:`Expert` with a ``miss_offset_m`` shifts to demonstrate a missed grasp.
    """

    points_m: tuple[tuple[float, float, float], ...]
    yaw_rad: float
    gripper: float
    speed_m_s: float | None = None
    relative: bool = False
    grasp: bool = False


@dataclass(frozen=True)
class Grip:
    """Hold the hand still and command the gripper opening ``gripper`` (0 closed, 1 open) for ``dwell_s``
    (default: the config's ``grasp_dwell_s``)."""

    gripper: float
    dwell_s: float | None = None


@dataclass(frozen=True)
class GoHome:
    """Joint-space move back to the home pose, then hold it so the last frame is at rest."""


@dataclass(frozen=True)
class Replan:
    """Segments made when this point of the plan is reached: ``make(arm)`` reads the simulator state."""

    make: Callable[[Any], list]


@dataclass(frozen=True)
class Servo:
    """Each tick, move the TCP toward ``target(arm)`` (3,) [m] by at most ``speed_m_s`` [m/s], until ``done(arm)``
    or for at most ``max_ticks`` control ticks."""

    target: Callable[[Any], np.ndarray]
    done: Callable[[Any], bool]
    yaw_rad: float
    gripper: float
    speed_m_s: float
    max_ticks: int


def nearest_equivalent_yaw(yaw_rad: float, symmetry_rad: float, reference_rad: float = 0.0) -> float:
    """The yaw [rad] equivalent to ``yaw_rad`` under a ``symmetry_rad`` rotation symmetry that is closest to
    ``reference_rad``."""
    return yaw_rad - symmetry_rad * round((yaw_rad - reference_rad) / symmetry_rad)


class TcpIK:
    """Damped-least-squares inverse kinematics of the TCP site on a private ``MjData`` of the model.

    Each solve runs a fixed number of iterations from the seed (no convergence test), with a null-space pull
    toward ``home_rad`` (7,) [rad] and the result clipped to the model's joint ranges.
    """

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
        """Joint positions (7,) [rad] that put the TCP at ``pos_m`` (3,) [m] pointing down with ``yaw_rad`` [rad],
        starting from ``q_seed_rad`` (7,)."""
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
            null = np.eye(len(self.dofs)) - np.linalg.pinv(jac) @ jac
            dq += null @ (NULLSPACE_GAIN * (self.home - q))
            q = np.clip(q + dq, self.lower, self.upper)
        return q


def _smooth_path(points: np.ndarray, blend_radius_m: float, step_m: float = PATH_STEP_M) -> np.ndarray:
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
    """Arc-length samples [m] every ``dt`` [s] of a rest-to-rest move of ``length_m`` with speed at most ``speed``
    [m/s] and acceleration at most ``accel`` [m/s^2]; the last sample is ``length_m``."""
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


def pick(object_site: str, grasp_z_m: float, hover_z_m: float, tries: int,
         then: Callable[[Any, float], list]) -> list:
    """Descend onto the object where it is now (yaw snapped to its 90-degree symmetry), close the gripper and
    continue with ``then(arm, grasp_yaw)``; if the fingers do not hold it, open, lift and try again (``tries``
    attempts in all; after the last one the plan continues with ``then`` whether or not the object is held).
    ``object_site`` marks the object's centre; ``grasp_z_m`` and ``hover_z_m`` are TCP heights [m]."""

    def approach(arm) -> list:
        x, y, _ = arm.data.site(object_site).xpos
        rot = arm.data.site(object_site).xmat.reshape(3, 3)
        yaw = nearest_equivalent_yaw(math.atan2(rot[1, 0], rot[0, 0]), math.pi / 2)
        return [Move(((x, y, hover_z_m), (x, y, grasp_z_m)), yaw, gripper=1.0, grasp=True), Grip(0.0),
                Replan(lambda now: held(now, yaw))]

    def held(arm, yaw: float) -> list:
        nonlocal tries
        tries -= 1
        if arm.grasped() or tries <= 0:
            return then(arm, yaw)
        return [Grip(1.0), Move(((0.0, 0.0, hover_z_m - grasp_z_m),), yaw, gripper=1.0, relative=True),
                Replan(approach)]

    return [Replan(approach)]


def place_in_hand(arm, object_site: str, place_m: tuple[float, float, float], hover_z_m: float,
                  yaw_rad: float) -> list:
    """Carry a grasped object so that *it* (not the TCP) lands at ``place_m``, release it and lift.

    The object's offset in the hand (all three axes) is measured after the grasp, so a grasp a centimetre off
    does not become a placement a centimetre off. The last ``place_approach_m`` is a servo that keeps
    re-measuring the offset (the object slips in the fingers on the way) and opens the gripper once the object
    is at the goal.
    """
    cfg: ExpertConfig = arm.cfg.expert
    goal = np.asarray(place_m, dtype=float)
    tcp = arm.tcp_pos_m()
    x, y, z = goal - (arm.data.site(object_site).xpos - tcp)

    def aim(now) -> np.ndarray:  # the TCP position that puts the object, as it sits in the hand now, at the goal
        return goal - (now.data.site(object_site).xpos - now.tcp_pos_m())

    def placed(now) -> bool:
        error = now.data.site(object_site).xpos - goal
        return bool(np.linalg.norm(error[:2]) < cfg.place_tolerance_m and abs(error[2]) < cfg.place_tolerance_m)

    return [
        Move(((tcp[0], tcp[1], hover_z_m), (x, y, hover_z_m), (x, y, z + cfg.place_approach_m)), yaw_rad,
             gripper=0.0),
        Servo(aim, placed, yaw_rad, gripper=0.0, speed_m_s=cfg.place_speed_m_s,
              max_ticks=int(round(cfg.place_max_s * arm.cfg.control_hz))),
        Grip(1.0, dwell_s=cfg.release_dwell_s),
        Move(((0.0, 0.0, hover_z_m - z),), yaw_rad, gripper=1.0, relative=True),
    ]


class Expert:
    """Runs a plan online against a :class:`SimArm`: :meth:`act` returns the next clean action, shape (8,) =
    7 absolute joint targets [rad] + gripper opening [0, 1], or None when the plan is done.

    Moves are expanded into a trajectory when they are reached; :class:`Replan` and :class:`Servo` read the
    simulator state at that moment, so the expert reacts to where objects really are (in hand, pushed aside).

    A demonstrated recovery: with ``miss_offset_m`` [m] every point of the first grasp descent (``Move.grasp``) is
    shifted that far along the hand's x axis (across the closing direction of the fingers; the sign picks the side),
    so the fingers close beside the object, on nothing, and the plan's retry (open, lift, approach again) is what
    the demo shows. The actions of that shifted descent and of the closing that follows are deliberate mistakes:
    :attr:`imitate` is False for them, True for every other action.
    """

    def __init__(self, arm, plan: list, *, miss_offset_m: float | None = None):
        self.arm = arm
        self.cfg: ExpertConfig = arm.cfg.expert
        self.dt = arm.cfg.control_dt_s
        self.ik = TcpIK(arm.model, arm.robot.home_rad, self.cfg.ik_damping, self.cfg.ik_iterations)
        self.home = np.asarray(arm.robot.home_rad, dtype=float)
        self.plan = list(plan)
        # (action, hand held still, TCP target z [m], to be imitated)
        self.queue: list[tuple[np.ndarray, bool, float, bool]] = []
        self.q = arm.joint_pos_rad()
        self.gripper = arm.gripper_opening()
        pos, rot = self.ik.forward(self.q)
        self.pos, self.yaw = pos, math.atan2(rot[1, 0], rot[0, 0])
        self._servo: Servo | None = None
        self._servo_ticks = 0
        #: whether the last action of :meth:`act` holds the hand still (gripper dwell, final settle)
        self.holding = False
        #: whether the last action of :meth:`act` is one a policy should learn (False: a demonstrated mistake)
        self.imitate = True
        self._target_z = float(self.pos[2])
        self._miss_offset_m = miss_offset_m
        self._missing = False  # between the shifted grasp descent and the end of the closing that follows it

    def act(self) -> np.ndarray | None:
        """The next action (8,): joint targets (7,) [rad] + gripper opening; None once the plan is done."""
        while not self.queue:
            if self._servo is not None:
                action = self._servo_step()
                if action is not None:
                    self.holding, self._target_z, self.imitate = False, float(self.pos[2]), True
                    return action
                continue
            if not self.plan:
                return None
            self._start(self.plan.pop(0))
        action, self.holding, self._target_z, self.imitate = self.queue.pop(0)
        return action

    @property
    def noise_allowed(self) -> bool:
        """Whether DART noise may perturb the current action: only in free space, i.e. while the hand moves and
        its target is at least ``noise_above_m`` above the table. Grasps, releases, pushes and pulls happen
        below that height; perturbed there the expert itself fails (the fingers knock the cube it just let go)."""
        return not self.holding and self._target_z >= self.cfg.noise_above_m

    def _start(self, seg) -> None:
        if isinstance(seg, Move):
            chain = [seg]
            while self.plan and isinstance(self.plan[0], Move) and not self.plan[0].relative and \
                    (self.plan[0].gripper, self.plan[0].speed_m_s) == (seg.gripper, seg.speed_m_s):
                chain.append(self.plan.pop(0))
            if self._miss_offset_m is not None and chain[-1].grasp:
                last = chain[-1]
                shift = self._miss_offset_m * np.array([math.cos(last.yaw_rad), math.sin(last.yaw_rad), 0.0])
                chain[-1] = replace(last, points_m=tuple(tuple(np.asarray(p) + shift) for p in last.points_m))
                self._miss_offset_m, self._missing = None, True
            self._move(chain, imitate=not self._missing)
        elif isinstance(seg, Grip):
            self.gripper = seg.gripper
            ticks = int(round((seg.dwell_s or self.cfg.grasp_dwell_s) / self.dt))
            self.queue.extend((np.append(self.q, self.gripper), True, float(self.pos[2]), not self._missing)
                              for _ in range(ticks))
            self._missing = False
        elif isinstance(seg, GoHome):
            self._go_home()
        elif isinstance(seg, Replan):
            self.plan[:0] = seg.make(self.arm)
        elif isinstance(seg, Servo):
            self._servo, self._servo_ticks = seg, 0
        else:
            raise TypeError(f"unknown plan segment {seg!r}; a plan holds Move, Grip, GoHome, Replan and Servo.")

    def _move(self, chain: list[Move], imitate: bool = True) -> None:
        start = self.pos.copy()
        points = np.array([start] + [start * m.relative + p for m in chain for p in m.points_m], dtype=float)
        path = _smooth_path(points, self.cfg.blend_radius_m)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        speed = chain[0].speed_m_s or self.cfg.speed_m_s
        yaw0, yaw1 = self.yaw, chain[-1].yaw_rad
        for s in _trapezoid(arc[-1], speed, self.cfg.accel_m_s2, self.dt):
            target = np.array([np.interp(s, arc, path[:, k]) for k in range(3)])
            frac = s / arc[-1] if arc[-1] > 0 else 1.0
            self.q = self.ik.solve(self.q, target, yaw0 + (yaw1 - yaw0) * frac)
            self.queue.append((np.append(self.q, chain[-1].gripper), False, float(target[2]), imitate))
        self.pos, self.yaw, self.gripper = path[-1], yaw1, chain[-1].gripper

    def _servo_step(self) -> np.ndarray | None:
        seg = self._servo
        if self._servo_ticks >= seg.max_ticks or seg.done(self.arm):
            self._servo = None
            return None
        self._servo_ticks += 1
        target = np.asarray(seg.target(self.arm), dtype=float)
        step = target - self.pos
        max_step = seg.speed_m_s * self.dt
        if np.linalg.norm(step) > max_step:
            step *= max_step / np.linalg.norm(step)
        self.pos = self.pos + step
        self.q = self.ik.solve(self.q, self.pos, seg.yaw_rad)
        self.yaw, self.gripper = seg.yaw_rad, seg.gripper
        return np.append(self.q, seg.gripper)

    def _go_home(self) -> None:
        home_z = float(self.ik.forward(self.home)[0][2])
        delta = self.home - self.q
        duration_s = max(HOME_MIN_S, float(np.max(np.abs(delta))) / HOME_MEAN_SPEED_RAD_S)
        n = int(math.ceil(duration_s / self.dt))
        for k in range(1, n + 1):
            u = k / n
            minimum_jerk = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
            self.queue.append((np.append(self.q + delta * minimum_jerk, self.gripper), False, home_z, True))
        settle = int(round(self.cfg.settle_s / self.dt))
        self.queue.extend((np.append(self.home, self.gripper), True, home_z, True) for _ in range(settle))
        self.q = self.home.copy()
        pos, rot = self.ik.forward(self.q)
        self.pos, self.yaw = pos, math.atan2(rot[1, 0], rot[0, 0])
