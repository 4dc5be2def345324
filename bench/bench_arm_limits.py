"""How far the simulated arm's joints get past their limits when commanded beyond them, and how fast they move.

    MUJOCO_GL=egl python bench/bench_arm_limits.py

Every joint is commanded to +1e30 rad, then -1e30 rad (and the reverse, and back and forth), all at once, through
the arm-side limits (sim_bridge/arm_limits.py), once with the robot description's ``arm_target_margin_rad`` and
once with none; printed: the largest measured excess beyond the joint range per joint [mrad], and each joint's
fastest measured speed driven alone to ±2147 rad as a fraction of its velocity limit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hypergoal.robot import load_robot
from hypergoal.sim_bridge.sim_arm import SimArm

SEQUENCES = ([1] * 80 + [-1] * 60, [-1] * 80 + [1] * 60, [1] * 40 + [-1] * 40 + [1] * 40)


def worst_excess_rad(robot) -> np.ndarray:
    """Largest measured excess beyond [lower, upper] per joint (J,) [rad] over SEQUENCES."""
    worst = np.zeros(robot.n_joints)
    with SimArm(robot=robot) as arm:
        for sequence in SEQUENCES:
            arm.reset("reach", "d0", 0, render=False)
            for sign in sequence:
                arm.apply(np.full(robot.n_joints, sign * 1e30), 1.0)
                q = arm.joint_pos_rad()
                worst = np.maximum(worst, np.maximum(q - robot.joint_upper_rad, robot.joint_lower_rad - q))
    return worst


def fastest_fraction(robot) -> np.ndarray:
    """Each joint's fastest measured speed, driven alone to ±2147 rad, over its velocity limit (J,)."""
    fraction = np.zeros(robot.n_joints)
    with SimArm(robot=robot) as arm:
        period_s = arm.limiter.period_s
        for joint in range(robot.n_joints):
            for sign in (1, -1):
                arm.reset("reach", "d0", 0, render=False)
                target = np.array(robot.home_rad, float)
                target[joint] = sign * 2147.0
                before = arm.joint_pos_rad()
                for _ in range(80):
                    arm.apply(target, 1.0)
                    now = arm.joint_pos_rad()
                    fraction = np.maximum(fraction, np.abs(now - before) / period_s / robot.joint_velocity_max_rad_s)
                    before = now
    return fraction


def main() -> None:
    robot = load_robot("panda")
    with_margin = worst_excess_rad(robot)
    without = worst_excess_rad(dataclasses.replace(robot, arm_target_margin_rad=0.0))
    print(f"excess beyond the joint range [mrad], joints 1-{robot.n_joints}:")
    print(f"  margin {robot.arm_target_margin_rad * 1e3:g} mrad: {np.round(with_margin * 1e3, 2).tolist()}")
    print(f"  no margin:  {np.round(without * 1e3, 2).tolist()}")
    print(f"fastest measured speed / velocity limit: {np.round(fastest_fraction(robot), 3).tolist()}")


if __name__ == "__main__":
    main()
