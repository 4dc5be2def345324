"""The safety filter every command passes (DESIGN §5): joint limits, max step per tick against both the measured
position and the last command sent, gripper range, and non-finite output -> hold. :class:`FeedbackCheck` judges
each measured state before it is trusted (no joint moving faster than the arm can, none far from where it was
commanded): feedback such as spoofed CAN frames cannot move the arm beyond one step from its last command."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hypergoal.robot import RobotDescription

#: why the filter changed a command (counted per run)
REASONS = ("joint_limit", "max_step", "gripper_range", "non_finite", "stale_observation", "implausible_feedback")


@dataclass
class SafetyFilter:
    """Limits for one arm at one control rate.

    ``lower_rad``/``upper_rad`` (J,): joint limits less the margin; ``max_step_rad`` (J,): largest allowed
    |target - measured| and |target - last command| per tick (velocity limit x period x fraction).
    ``last_rad`` (J,): the targets of the last command this filter let out (None before the first).
    ``counts``: commands changed, per reason.
    """

    lower_rad: np.ndarray
    upper_rad: np.ndarray
    max_step_rad: np.ndarray
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REASONS, 0))
    last_rad: np.ndarray | None = None

    def __post_init__(self) -> None:  # scratch arrays: the filter allocates nothing per tick
        n = len(self.max_step_rad)
        self._low, self._high = np.zeros(n), np.zeros(n)
        self._mask = np.zeros(n, bool)

    @classmethod
    def for_robot(cls, robot: RobotDescription, control_hz: float, *, max_step_fraction: float = 1.0,
                  joint_limit_margin_rad: float = 0.02) -> SafetyFilter:
        lower = np.asarray(robot.joint_lower_rad, np.float64) + joint_limit_margin_rad
        upper = np.asarray(robot.joint_upper_rad, np.float64) - joint_limit_margin_rad
        step = np.asarray(robot.joint_velocity_max_rad_s, np.float64) * max_step_fraction / control_hz
        return cls(lower, upper, step)

    def _sent(self, out: np.ndarray) -> None:
        if self.last_rad is None:
            self.last_rad = out.copy()
        else:
            self.last_rad[:] = out

    def hold(self, joint_pos_rad: np.ndarray, gripper: float, out: np.ndarray) -> float:
        """Targets that keep the arm where it is (measured positions, clamped into the limits)."""
        np.clip(joint_pos_rad, self.lower_rad, self.upper_rad, out=out)
        self._sent(out)
        return float(np.clip(gripper, 0.0, 1.0)) if np.isfinite(gripper) else 1.0

    def hold_commanded(self, joint_pos_rad: np.ndarray, gripper: float, out: np.ndarray) -> float:
        """Targets that keep the arm where it was last commanded (``last_rad``; the measured positions before any
        command), for a stop whose cause is the feedback itself."""
        if self.last_rad is None:
            return self.hold(joint_pos_rad, gripper, out)
        out[:] = self.last_rad
        return float(np.clip(gripper, 0.0, 1.0)) if np.isfinite(gripper) else 1.0

    def filter(self, targets_rad: np.ndarray, gripper: float, joint_pos_rad: np.ndarray, gripper_now: float,
               out: np.ndarray) -> float:
        """Write safe joint targets (J,) [rad] into ``out`` and return the safe gripper opening.

        ``targets_rad``/``gripper`` are the policy's; ``joint_pos_rad``/``gripper_now`` the arm's measured state.
        Non-finite anywhere -> hold (measured positions, current gripper). Otherwise the target is clipped to within
        ``max_step_rad`` of the measured position and of the last command; a joint whose measured position lies
        more than two steps from its last command (the two bounds do not meet) keeps its last command
        (``implausible_feedback``). The result is clipped to the joint limits, the gripper to [0, 1].
        """
        if not (np.all(np.isfinite(targets_rad)) and np.isfinite(gripper)):
            self.counts["non_finite"] += 1
            return self.hold(joint_pos_rad, gripper_now, out)
        step, low, high, mask = self.max_step_rad, self._low, self._high, self._mask
        if self.last_rad is None:
            np.subtract(joint_pos_rad, step, out=low)
            np.add(joint_pos_rad, step, out=high)
        else:
            np.maximum(joint_pos_rad, self.last_rad, out=low)
            low -= step
            np.minimum(joint_pos_rad, self.last_rad, out=high)
            high += step
            if np.greater(low, high, out=mask).any():
                self.counts["implausible_feedback"] += 1
                np.copyto(low, self.last_rad, where=mask)
                np.copyto(high, self.last_rad, where=mask)
        np.clip(targets_rad, low, high, out=out)
        if np.not_equal(out, targets_rad, out=mask).any():
            self.counts["max_step"] += 1
        if np.less(out, self.lower_rad, out=mask).any() or np.greater(out, self.upper_rad, out=mask).any():
            self.counts["joint_limit"] += 1
            np.clip(out, self.lower_rad, self.upper_rad, out=out)
        self._sent(out)
        if not 0.0 <= gripper <= 1.0:
            self.counts["gripper_range"] += 1
            gripper = min(max(gripper, 0.0), 1.0)
        return float(gripper)


class FeedbackCheck:
    """Whether measured joint states are plausible before the loop trusts them.

    A joint whose measured position moved faster than ``speed_max_rad_s`` (J,) [rad/s] between two states (over
    their arrival interval, at least ``period_s``), or lies more than ``tracking_max_rad`` (J,) [rad] from the last
    command, is implausible: the arm cannot move so, so the state is spoofed, corrupted or the arm is not following.
    """

    def __init__(self, robot: RobotDescription, speed_max_rad_s: np.ndarray, tracking_max_rad: np.ndarray,
                 period_s: float):
        self.joint_names = robot.joint_names
        self.speed_max_rad_s = np.asarray(speed_max_rad_s, np.float64)
        self.tracking_max_rad = np.asarray(tracking_max_rad, np.float64)
        self.period_s = float(period_s)
        self._last_pos: np.ndarray | None = None
        self._last_stamp_ns = 0
        n = robot.n_joints
        self._gap, self._bound, self._mask = np.zeros(n), np.zeros(n), np.zeros(n, bool)

    @classmethod
    def for_robot(cls, robot: RobotDescription, control_hz: float, safety: SafetyFilter, *,
                  feedback_speed_fraction: float, tracking_error_max_steps: float) -> FeedbackCheck:
        speed = np.asarray(robot.joint_velocity_max_rad_s, np.float64) * feedback_speed_fraction
        return cls(robot, speed, safety.max_step_rad * tracking_error_max_steps, 1.0 / control_hz)

    def check(self, joint_pos_rad: np.ndarray, stamp_ns: int, last_command_rad: np.ndarray | None) -> str | None:
        """None when the state (positions (J,) [rad], arrival [ns]) is plausible, else one sentence why not."""
        gap, bound, mask = self._gap, self._bound, self._mask
        if self._last_pos is not None and stamp_ns != self._last_stamp_ns:
            dt_s = max((stamp_ns - self._last_stamp_ns) * 1e-9, self.period_s)
            np.abs(np.subtract(joint_pos_rad, self._last_pos, out=gap), out=gap)
            np.multiply(self.speed_max_rad_s, dt_s, out=bound)
            if np.greater(gap, bound, out=mask).any():
                j = int(np.argmax(gap - bound))
                return (f"the measured {self.joint_names[j]} moved {gap[j]:.3f} rad in {dt_s:.3f} s, faster than "
                        f"the arm can ({self.speed_max_rad_s[j]:.3g} rad/s); the joint feedback is implausible "
                        f"(spoofed, corrupted or a faulty encoder), so the arm holds its last command")
        if self._last_pos is None:
            self._last_pos = np.array(joint_pos_rad, np.float64)
        else:
            self._last_pos[:] = joint_pos_rad
        self._last_stamp_ns = stamp_ns
        if last_command_rad is not None:
            np.abs(np.subtract(joint_pos_rad, last_command_rad, out=gap), out=gap)
            if np.greater(gap, self.tracking_max_rad, out=mask).any():
                j = int(np.argmax(gap - self.tracking_max_rad))
                return (f"the measured {self.joint_names[j]} is {gap[j]:.3f} rad from its last command (at most "
                        f"{self.tracking_max_rad[j]:.3f} rad is plausible); the joint feedback is implausible or the "
                        f"arm is not following, so it holds its last command")
        return None
