"""What the arm side enforces on every commanded motion, whatever the host sends (docs/protocol.md §3).

:class:`MotionLimiter` is the simulated arm's last line of defence, as a real arm's controller is: each control
period it clips the commanded joint targets into the robot description's joint range (less its
``arm_target_margin_rad``, so that the simulated joints, which the others' motion can carry a little past their
targets, never pass a limit), then limits the sequence of
applied targets per joint in velocity, acceleration and jerk (finite differences over the control period), and
slows each joint so that it can always stop inside its range at its acceleration limit (no overshoot of a limit by
the commanded motion). :class:`MissedCommandStop` holds the arm once ``missed_command_periods_max`` control periods
in a row brought no command while it moves. Both count every intervention for ``ctl/stats``.
"""

from __future__ import annotations

import numpy as np

from hypergoal.robot import RobotDescription

#: what the limiter can change, counted once per control period in which it changed any joint
LIMIT_KINDS = ("position", "velocity", "braking", "acceleration", "jerk", "non_finite")
#: the applied targets count as moving while any joint's commanded speed exceeds this [rad/s]
MOVING_RAD_S = 1e-3
#: a clip that changes a value by no more than this is rounding, not an intervention
_EPS = 1e-12


def _stopping_speed(distance_rad: np.ndarray, accel_rad_s2: np.ndarray, period_s: float) -> np.ndarray:
    """The fastest speed (J,) [rad/s] from which a joint stepping every ``period_s`` (this period's step included)
    and then slowing by ``accel_rad_s2`` x ``period_s`` each period still stops within ``distance_rad`` (≥ 0).

    With dv = a·T the steps are v, v - dv, ... (n + 1 of them), covering T·((n + 1)·v - dv·n·(n + 1)/2); n is the
    largest whole number with T·dv·n·(n + 1)/2 ≤ d. Without an acceleration limit (inf) it is d / T.
    """
    finite = np.isfinite(accel_rad_s2)
    dv = np.where(finite, accel_rad_s2, 1.0) * period_s
    n = np.floor((np.sqrt(1.0 + 8.0 * distance_rad / (dv * period_s)) - 1.0) / 2.0)
    speed = (distance_rad / period_s + dv * n * (n + 1) / 2.0) / (n + 1)
    return np.where(finite, speed, distance_rad / period_s)


class MotionLimiter:
    """Joint range and rate limits of one arm at one control period ``period_s``. ``lower_rad``/``upper_rad``
    (J,): the range targets are clipped into (the joint limits less the margin).

    State: the targets applied last (J,) [rad] and their velocity [rad/s] and acceleration [rad/s²] (finite
    differences). :meth:`reset` starts it at rest at the measured positions; :meth:`limit` turns a command into the
    targets to apply. ``counts[kind]``: control periods in which ``kind`` changed the command (``LIMIT_KINDS``).
    """

    def __init__(self, robot: RobotDescription, period_s: float):
        n = robot.n_joints
        self.period_s = float(period_s)
        self.margin_rad = float(robot.arm_target_margin_rad)
        self.lower_rad = np.asarray(robot.joint_lower_rad, np.float64) + self.margin_rad
        self.upper_rad = np.asarray(robot.joint_upper_rad, np.float64) - self.margin_rad
        self.velocity_max_rad_s = np.asarray(robot.joint_velocity_max_rad_s, np.float64)
        accel, jerk = robot.joint_acceleration_max_rad_s2, robot.joint_jerk_max_rad_s3
        self.acceleration_max_rad_s2 = np.full(n, np.inf) if accel is None else np.asarray(accel, np.float64)
        self.jerk_max_rad_s3 = np.full(n, np.inf) if jerk is None else np.asarray(jerk, np.float64)
        self.counts = dict.fromkeys(LIMIT_KINDS, 0)
        self.clipped_per_joint = np.zeros(n, np.int64)
        self._pos = np.clip(np.asarray(robot.home_rad, np.float64), self.lower_rad, self.upper_rad)
        self._vel = np.zeros(n)
        self._acc = np.zeros(n)

    def reset(self, joint_pos_rad: np.ndarray) -> None:
        """Start at rest at ``joint_pos_rad`` (J,) [rad] (clipped into the range); counts are kept."""
        self._pos = np.clip(np.asarray(joint_pos_rad, np.float64), self.lower_rad, self.upper_rad)
        self._vel[:] = 0.0
        self._acc[:] = 0.0

    @property
    def applied_rad(self) -> np.ndarray:
        """The targets applied last (J,) [rad] (a copy)."""
        return self._pos.copy()

    @property
    def moving(self) -> bool:
        """Whether the applied targets still move (any joint faster than ``MOVING_RAD_S``)."""
        return bool(np.any(np.abs(self._vel) > MOVING_RAD_S))

    def _count(self, kind: str, before: np.ndarray, after: np.ndarray) -> None:
        if np.any(np.abs(after - before) > _EPS):
            self.counts[kind] += 1

    def limit(self, targets_rad: np.ndarray) -> np.ndarray:
        """The targets (J,) [rad] to apply this period for the commanded ``targets_rad`` (J,) [rad].

        A command with a non-finite value is counted and replaced by a stop (the target of the previous period).
        """
        t = self.period_s
        targets = np.asarray(targets_rad, np.float64)
        if not np.all(np.isfinite(targets)):
            self.counts["non_finite"] += 1
            targets = self._pos.copy()
        inside = np.clip(targets, self.lower_rad, self.upper_rad)
        outside = np.abs(inside - targets) > _EPS
        if outside.any():
            self.counts["position"] += 1
            self.clipped_per_joint += outside
        wanted = (inside - self._pos) / t
        vel = np.clip(wanted, -self.velocity_max_rad_s, self.velocity_max_rad_s)
        self._count("velocity", wanted, vel)
        up = _stopping_speed(np.maximum(self.upper_rad - self._pos, 0.0), self.acceleration_max_rad_s2, t)
        down = _stopping_speed(np.maximum(self._pos - self.lower_rad, 0.0), self.acceleration_max_rad_s2, t)
        braked = np.clip(vel, -down, up)
        self._count("braking", vel, braked)
        wanted_acc = (braked - self._vel) / t
        acc = np.clip(wanted_acc, -self.acceleration_max_rad_s2, self.acceleration_max_rad_s2)
        self._count("acceleration", wanted_acc, acc)
        jerk_step = self.jerk_max_rad_s3 * t
        smooth = np.clip(acc, self._acc - jerk_step, self._acc + jerk_step)
        self._count("jerk", acc, smooth)
        vel = np.clip(self._vel + smooth * t, -self.velocity_max_rad_s, self.velocity_max_rad_s)
        pos = np.clip(self._pos + vel * t, self.lower_rad, self.upper_rad)
        vel = (pos - self._pos) / t
        self._acc = (vel - self._vel) / t
        self._vel, self._pos = vel, pos
        return pos.copy()

    def stats(self) -> dict:
        """Counts for ctl/stats: ``{kind: periods}`` and ``position_per_joint`` (J,)."""
        return {**self.counts, "position_per_joint": self.clipped_per_joint.tolist()}

    def info(self) -> dict:
        """The limits for ctl/info (per joint, in the robot description's units; null where not limited)."""
        finite = lambda a: a.tolist() if np.all(np.isfinite(a)) else None  # noqa: E731
        return {"joint_lower_rad": (self.lower_rad - self.margin_rad).tolist(),
                "joint_upper_rad": (self.upper_rad + self.margin_rad).tolist(), "target_margin_rad": self.margin_rad,
                "joint_velocity_max_rad_s": self.velocity_max_rad_s.tolist(),
                "joint_acceleration_max_rad_s2": finite(self.acceleration_max_rad_s2),
                "joint_jerk_max_rad_s3": finite(self.jerk_max_rad_s3), "period_s": self.period_s}


class MissedCommandStop:
    """Holds the arm (at the positions measured when the hold began) once ``periods_max`` control periods in a
    row brought no new command while the arm moves, until a new command arrives; counts each such hold."""

    def __init__(self, periods_max: int | None):
        self.periods_max = periods_max
        self.holds = 0
        self._last_arrival_ns: int | None = None
        self._missed = 0
        self._hold_rad: np.ndarray | None = None

    def reset(self) -> None:
        """A new episode: nothing missed, no hold."""
        self._last_arrival_ns, self._missed, self._hold_rad = None, 0, None

    def check(self, arrival_ns: int | None, moving: bool, measured_rad: np.ndarray) -> np.ndarray | None:
        """Per control period: ``arrival_ns`` of the command the arm follows (None: none), whether the arm moves,
        the measured positions (J,) [rad]. Returns the hold targets (J,) [rad], or None to follow the command."""
        if arrival_ns is None or arrival_ns != self._last_arrival_ns:
            self._last_arrival_ns, self._missed, self._hold_rad = arrival_ns, 0, None
            return None
        if self._hold_rad is not None:
            return self._hold_rad
        self._missed += 1
        if self.periods_max is not None and moving and self._missed >= self.periods_max:
            self.holds += 1
            self._hold_rad = np.array(measured_rad, np.float64)
            return self._hold_rad
        return None
