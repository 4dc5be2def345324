"""The safety filter every command passes (DESIGN §5): joint limits, max step per tick, gripper range, and
non-finite output -> hold. On any doubt the arm holds position."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hypergoal.robot import RobotDescription

#: why the filter changed a command (counted per run)
REASONS = ("joint_limit", "max_step", "gripper_range", "non_finite", "stale_observation")


@dataclass
class SafetyFilter:
    """Limits for one arm at one control rate.

    ``lower_rad``/``upper_rad`` (J,): joint limits less the margin; ``max_step_rad`` (J,): largest allowed
    |target - measured| per tick (velocity limit x period x fraction). ``counts``: commands changed, per reason.
    """

    lower_rad: np.ndarray
    upper_rad: np.ndarray
    max_step_rad: np.ndarray
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REASONS, 0))

    @classmethod
    def for_robot(cls, robot: RobotDescription, control_hz: float, *, max_step_fraction: float = 1.0,
                  joint_limit_margin_rad: float = 0.02) -> SafetyFilter:
        lower = np.asarray(robot.joint_lower_rad, np.float64) + joint_limit_margin_rad
        upper = np.asarray(robot.joint_upper_rad, np.float64) - joint_limit_margin_rad
        step = np.asarray(robot.joint_velocity_max_rad_s, np.float64) * max_step_fraction / control_hz
        return cls(lower, upper, step)

    def hold(self, joint_pos_rad: np.ndarray, gripper: float, out: np.ndarray) -> float:
        """Targets that keep the arm where it is (measured positions, clamped into the limits)."""
        np.clip(joint_pos_rad, self.lower_rad, self.upper_rad, out=out)
        return float(np.clip(gripper, 0.0, 1.0)) if np.isfinite(gripper) else 1.0

    def filter(self, targets_rad: np.ndarray, gripper: float, joint_pos_rad: np.ndarray, gripper_now: float,
               out: np.ndarray) -> float:
        """Write safe joint targets (J,) [rad] into ``out`` and return the safe gripper opening.

        ``targets_rad``/``gripper`` are the policy's; ``joint_pos_rad``/``gripper_now`` the arm's measured state.
        Non-finite anywhere -> hold (measured positions, current gripper). Otherwise the step from the measured
        position is clipped to ``max_step_rad``, the result to the joint limits, the gripper to [0, 1].
        """
        if not (np.all(np.isfinite(targets_rad)) and np.isfinite(gripper)):
            self.counts["non_finite"] += 1
            return self.hold(joint_pos_rad, gripper_now, out)
        np.subtract(targets_rad, joint_pos_rad, out=out)
        if np.any(np.abs(out) > self.max_step_rad):
            self.counts["max_step"] += 1
            np.clip(out, -self.max_step_rad, self.max_step_rad, out=out)
        out += joint_pos_rad
        if np.any(out < self.lower_rad) or np.any(out > self.upper_rad):
            self.counts["joint_limit"] += 1
            np.clip(out, self.lower_rad, self.upper_rad, out=out)
        if not 0.0 <= gripper <= 1.0:
            self.counts["gripper_range"] += 1
            gripper = min(max(gripper, 0.0), 1.0)
        return float(gripper)
