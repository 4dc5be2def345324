"""The robot description shared by the runtime, drivers and the simulator (``config/robots/*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hypergoal.config import config_path, load_yaml, require_finite
from hypergoal.errors import ConfigError


@dataclass(frozen=True)
class RobotDescription:
    """Joint names, limits and home pose of an arm with a parallel gripper.

    Arrays have shape (n_joints,) and are in radians (or rad/s); the gripper is described by its
    maximal opening [m]. Gripper commands and readings are opening fractions in [0, 1] (1 = open).
    """

    name: str
    joint_names: tuple[str, ...]
    joint_lower_rad: np.ndarray
    joint_upper_rad: np.ndarray
    joint_velocity_max_rad_s: np.ndarray
    home_rad: np.ndarray
    gripper_width_max_m: float

    @property
    def n_joints(self) -> int:
        """The number of arm joints (the gripper not included)."""
        return len(self.joint_names)


def load_robot(name_or_path: str | Path = "panda") -> RobotDescription:
    """Load a robot description by name (``config/robots/<name>.yaml``) or from a YAML path."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = config_path(f"robots/{name_or_path}.yaml")
        if not path.exists() or "joint_names" not in load_yaml(path):
            # config/robots/ also holds arm connection configs (driver: ...); only descriptions are robots here
            known = sorted(p.stem for p in config_path("robots").glob("*.yaml") if "joint_names" in load_yaml(p))
            raise ConfigError(f"no robot named {name_or_path!r}; robots are: {', '.join(known)}.")
    raw = load_yaml(path)
    try:
        names = tuple(str(n) for n in raw["joint_names"])
        arrays = {
            key: np.array(require_finite(key, raw[key], positive=key.endswith("max_rad_s")))
            for key in ("joint_lower_rad", "joint_upper_rad", "joint_velocity_max_rad_s", "home_rad")
        }
        gripper = require_finite("gripper_width_max_m", raw["gripper_width_max_m"], positive=True)[0]
    except KeyError as err:
        raise ConfigError(f"robot file {path} lacks the key {err}; see the shipped config/robots/panda.yaml.") from err
    for key, arr in arrays.items():
        if arr.shape != (len(names),):
            raise ConfigError(f"robot file {path}: {key} has {arr.size} values for {len(names)} joints; give one "
                              f"value per joint.")
    if not np.all(arrays["joint_lower_rad"] < arrays["joint_upper_rad"]):
        raise ConfigError(f"robot file {path}: every joint_lower_rad must be below its joint_upper_rad; fix the "
                          f"limits.")
    home = arrays["home_rad"]
    if np.any(home < arrays["joint_lower_rad"]) or np.any(home > arrays["joint_upper_rad"]):
        raise ConfigError(f"robot file {path}: home_rad lies outside the joint limits; move it inside them.")
    for arr in arrays.values():
        arr.setflags(write=False)
    return RobotDescription(name=str(raw.get("name", path.stem)), joint_names=names,
                            gripper_width_max_m=gripper, **arrays)
