"""The robot description shared by the runtime, drivers and the simulator (``config/robots/*.yaml``, one schema:
:class:`RobotFile`)."""

from __future__ import annotations

import re

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hypergoal.config import config_path, load_yaml
from hypergoal.errors import ConfigError
from hypergoal.schema import Invalid, parse, spec


#: what a joint name may be: it goes into messages, CSV headers and ROS 2 JointState names
_JOINT_NAME = re.compile(r"[A-Za-z0-9_.\-]{1,64}")


@dataclass(frozen=True)
class RobotDescription:
    """Joint names, limits and home pose of an arm with a parallel gripper.

    Arrays have shape (n_joints,) and are in radians (or rad/s, rad/s², rad/s³); the gripper is described by its
    maximal opening [m]. Gripper commands and readings are opening fractions in [0, 1] (1 = open).
    ``joint_acceleration_max_rad_s2`` / ``joint_jerk_max_rad_s3`` (None where the file gives none: not limited)
    ``missed_command_periods_max`` (None: no such stop) and ``arm_target_margin_rad`` are what the arm side
    enforces (docs/protocol.md §3).
    """

    name: str
    joint_names: tuple[str, ...]
    joint_lower_rad: np.ndarray
    joint_upper_rad: np.ndarray
    joint_velocity_max_rad_s: np.ndarray
    home_rad: np.ndarray
    gripper_width_max_m: float
    joint_acceleration_max_rad_s2: np.ndarray | None = None
    joint_jerk_max_rad_s3: np.ndarray | None = None
    missed_command_periods_max: int | None = None
    arm_target_margin_rad: float = 0.0

    @property
    def n_joints(self) -> int:
        """The number of arm joints (the gripper not included)."""
        return len(self.joint_names)


@dataclass(frozen=True, kw_only=True)
class RobotFile:
    """A robot description, ``config/robots/<name>.yaml`` with ``joint_names``: joints, limits and home pose."""

    name: str | None = spec("robot name (default: the file name)", default=None, pattern=r"[A-Za-z0-9_-]{1,64}")
    joint_names: tuple[str, ...] = spec("joint names in command order (letters, digits, _ . -)", min_items=1,
                                        max_items=64)
    joint_lower_rad: tuple[float, ...] = spec("lower joint limits [rad]")
    joint_upper_rad: tuple[float, ...] = spec("upper joint limits [rad]")
    joint_velocity_max_rad_s: tuple[float, ...] = spec("joint velocity limits [rad/s]", items_gt=0)
    home_rad: tuple[float, ...] = spec("home pose [rad], inside the limits")
    gripper_width_max_m: float = spec("the gripper's maximal opening [m]", gt=0, le=1)
    joint_acceleration_max_rad_s2: tuple[float, ...] | None = spec(
        "joint acceleration limits the arm side enforces on commanded motion [rad/s^2] (omitted: none)",
        default=None, items_gt=0)
    joint_jerk_max_rad_s3: tuple[float, ...] | None = spec(
        "joint jerk limits the arm side enforces on commanded motion [rad/s^3] (omitted: none)", default=None,
        items_gt=0)
    missed_command_periods_max: int | None = spec(
        "the arm side holds after this many consecutive control periods without a command while it moves "
        "(omitted: only the command watchdog)", default=None, ge=1, le=1000)
    arm_target_margin_rad: float = spec("the arm side clips targets this far inside the joint limits [rad]",
                                        default=0.0, ge=0, le=0.1)

    def check(self) -> None:
        n = len(self.joint_names)
        for key in ("joint_lower_rad", "joint_upper_rad", "joint_velocity_max_rad_s", "home_rad",
                    "joint_acceleration_max_rad_s2", "joint_jerk_max_rad_s3"):
            if getattr(self, key) is not None and len(getattr(self, key)) != n:
                raise Invalid(key, f"has {len(getattr(self, key))} values for {n} joints; give one value per joint")
        for name in self.joint_names:
            if not _JOINT_NAME.fullmatch(name):
                raise Invalid("joint_names", f"holds {name!r}; a joint name is 1-64 letters, digits, '_', '.' or '-'")
        for name, lo, hi, home in zip(self.joint_names, self.joint_lower_rad, self.joint_upper_rad, self.home_rad):
            if not lo < hi:
                raise Invalid("joint_lower_rad", f"must be below joint_upper_rad for {name!r}, got {lo} >= {hi}")
            if not lo <= home <= hi:
                raise Invalid("home_rad", f"lies outside the joint limits for {name!r}; move it inside them")


def _is_description(path: Path) -> bool:
    try:
        return "joint_names" in load_yaml(path)
    except ConfigError:
        return False


def load_robot(name_or_path: str | Path = "panda") -> RobotDescription:
    """Load a robot description by name (``config/robots/<name>.yaml``) or from a YAML path."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = config_path(f"robots/{name_or_path}.yaml")
        try:
            found = path.is_file() and _is_description(path)
        except OSError:  # a name no file system takes (too long, a NUL byte)
            found = False
        if not found:
            # config/robots/ also holds arm connection configs (driver: ...); only descriptions are robots here
            known = sorted(p.stem for p in config_path("robots").glob("*.yaml") if _is_description(p))
            raise ConfigError(f"no robot named {name_or_path!r}; robots are: {', '.join(known)}.")
    doc = parse(RobotFile, load_yaml(path), what=f"robot file {path}", hint="see the shipped config/robots/panda.yaml",
                error=ConfigError)
    arrays = {key: np.array(getattr(doc, key), dtype=np.float64)
              for key in ("joint_lower_rad", "joint_upper_rad", "joint_velocity_max_rad_s", "home_rad")}
    for key in ("joint_acceleration_max_rad_s2", "joint_jerk_max_rad_s3"):
        if getattr(doc, key) is not None:
            arrays[key] = np.array(getattr(doc, key), dtype=np.float64)
    for arr in arrays.values():
        arr.setflags(write=False)
    return RobotDescription(name=doc.name or path.stem, joint_names=doc.joint_names,
                            gripper_width_max_m=doc.gripper_width_max_m,
                            missed_command_periods_max=doc.missed_command_periods_max,
                            arm_target_margin_rad=doc.arm_target_margin_rad, **arrays)
