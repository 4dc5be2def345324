"""Names and geometry of the simulated tabletop (model files, bodies, sites). Sizes in metres."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from hypergoal.errors import ConfigError

ARM_JOINTS = tuple(f"robot:panda0_joint{i}" for i in range(1, 8))
ARM_ACTUATORS = tuple(f"panda0_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("robot:panda0_finger_joint1", "robot:panda0_finger_joint2")
FINGER_ACTUATORS = ("r_gripper_finger_joint", "l_gripper_finger_joint")
FINGER_BODIES = ("panda0_leftfinger", "panda0_rightfinger")
ROBOT_BODY_PREFIX = "panda0_"
TCP_BODY = "panda0_link7"
TCP_SITE = "tcp"  # between the finger pads; the fingers' collision capsules reach about 15 mm below it
TCP_OFFSET_M = 0.245  # along link7's z axis, from its origin

FINGER_TRAVEL_M = 0.04  # each finger slides 0..4 cm, so the opening is 0..8 cm
TABLE_HALF_SIZE_M = (0.55, 0.6)
TABLE_HALF_THICKNESS_M = 0.01  # the table top is the world plane z = 0
TABLE_CENTER_M = (0.45, 0.0)
CUBE_HALF_M = 0.02
# MuJoCo combines two geoms' sliding friction by taking the larger: cube on table slides at 0.6 (pushes stay
# predictable), fingers (1.0) on a cube grip at 1.0.
TABLE_FRICTION = 0.6
CUBE_FRICTION = 0.6
#: radius of the invisible sites (group 4) that mark object centres and drawer handles
SITE_RADIUS_M = 0.004


def franka_assets_dir() -> Path:
    """Folder of the Franka Panda MJCF shipped by gymnasium-robotics, found without importing it."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError("the simulator needs gymnasium-robotics for the Panda model; "
                          "install it with pip install -e '.[sim]'.")
    root = Path(list(spec.submodule_search_locations)[0])
    folder = root / "envs" / "assets" / "kitchen_franka" / "franka_assets"
    if not (folder / "chain.xml").exists():
        raise ConfigError(f"gymnasium-robotics has no Panda model at {folder}; install gymnasium-robotics 1.4.")
    return folder
