"""Config files load, validate and agree with the simulated arm."""

import numpy as np
import pytest

from hypergoal.config import load_sim_config
from hypergoal.errors import ConfigError
from hypergoal.robot import load_robot

PANDA_YAML = """
name: test
joint_names: [a, b]
joint_lower_rad: [-1.0, -1.0]
joint_upper_rad: [1.0, 1.0]
joint_velocity_max_rad_s: [{v}, 1.0]
home_rad: [0.0, {h}]
gripper_width_max_m: 0.08
"""


def test_panda_description():
    robot = load_robot("panda")
    assert robot.n_joints == 7
    assert np.all(robot.joint_lower_rad < robot.home_rad) and np.all(robot.home_rad < robot.joint_upper_rad)
    with pytest.raises(ValueError):
        robot.home_rad[0] = 1.0  # frozen arrays


@pytest.mark.parametrize("v,h,message", [("nan", "0.0", "finite"), ("-1.0", "0.0", "positive"),
                                         ("0.0", "0.0", "positive"), ("1.0", "2.0", "outside")])
def test_robot_file_is_validated(tmp_path, v, h, message):
    path = tmp_path / "arm.yaml"
    path.write_text(PANDA_YAML.format(v=v, h=h))
    with pytest.raises(ConfigError, match=message):
        load_robot(path)


def test_unknown_robot_lists_the_known_ones():
    with pytest.raises(ConfigError, match="robots are: panda"):
        load_robot("ur5")


def test_sim_timing_is_derived_from_rates():
    cfg = load_sim_config()
    assert cfg.substeps * cfg.sim_dt_s == pytest.approx(1.0 / cfg.control_hz)
    assert cfg.max_episode_steps == round(cfg.max_episode_s * cfg.control_hz)


def test_sim_joint_ranges_stay_inside_the_robot_limits():
    from hypergoal.sim_bridge import constants as C
    from hypergoal.sim_bridge.sim_arm import SimArm

    robot = load_robot("panda")
    with SimArm() as arm:
        arm.reset("reach", "d0", 0)
        ranges = np.array([arm.model.joint(j).range for j in C.ARM_JOINTS])
    assert np.all(ranges[:, 0] >= robot.joint_lower_rad - 1e-6)
    assert np.all(ranges[:, 1] <= robot.joint_upper_rad + 1e-6)
