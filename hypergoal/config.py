"""Loading of the YAML files under ``config/``: one source of truth for every number."""

from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hypergoal.errors import ConfigError


def _config_dir() -> Path:
    # The repository's top-level config/ folder is installed as the data package hypergoal._config.
    spec = importlib.util.find_spec("hypergoal._config")
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError("the hypergoal config files are not installed; reinstall with pip install -e .")
    return Path(list(spec.submodule_search_locations)[0])


CONFIG_DIR = _config_dir()


def config_path(relative: str) -> Path:
    """Path of a file under the installed ``config/`` folder (shipped as package data)."""
    return CONFIG_DIR / relative


def load_yaml(path: Path | str) -> dict[str, Any]:
    """Read a YAML mapping, with a clear error when the file is missing or not a mapping."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"cannot read config file {path} ({err.strerror or err}); check the path.") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"config file {path} is not valid YAML ({err}); fix its syntax.") from err
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping at its top level.")
    return data


def require_finite(name: str, values: Any, *, positive: bool = False) -> tuple[float, ...]:
    """Return ``values`` (a number or a list) as a tuple of floats, refusing NaN, inf and (optionally) values <= 0."""
    items = values if isinstance(values, (list, tuple)) else [values]
    try:
        floats = tuple(float(v) for v in items)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"config value {name} must be numbers, got {values!r}.") from err
    if not floats:
        raise ConfigError(f"config value {name} must hold at least one number, got {values!r}.")
    if not all(math.isfinite(v) for v in floats):
        raise ConfigError(f"config value {name} must be finite, got {values!r}.")
    if positive and not all(v > 0 for v in floats):
        raise ConfigError(f"config value {name} must be positive, got {values!r}.")
    return floats


def _point_m(name: str, values: Any) -> tuple[float, float, float]:
    """A finite (x, y, z) point [m] from the config."""
    floats = require_finite(name, values)
    if len(floats) != 3:
        raise ConfigError(f"config value {name} must be three numbers (x, y, z), got {values!r}.")
    return floats[0], floats[1], floats[2]


@dataclass(frozen=True)
class CameraConfig:
    """The fixed front camera: image size [px], vertical field of view [deg], position and look-at point in the
    world frame [m]."""

    name: str
    width_px: int
    height_px: int
    fovy_deg: float
    pos_m: tuple[float, float, float]
    lookat_m: tuple[float, float, float]


@dataclass(frozen=True)
class ExpertConfig:
    """Scripted-expert motion parameters (see ``sim_bridge/expert.py``)."""

    speed_m_s: float
    accel_m_s2: float
    blend_radius_m: float
    ik_damping: float
    ik_iterations: int
    settle_s: float
    grasp_dwell_s: float
    release_dwell_s: float
    place_approach_m: float   # the last stretch above a placement is servoed on the measured object
    place_speed_m_s: float
    place_tolerance_m: float  # the object is let go once it is this close to its goal
    place_max_s: float        # ... or after this long
    noise_above_m: float      # DART noise only while the hand's target is this high above the table
    miss_offset_m: float      # a demonstrated missed grasp (hypergoal-collect --miss-fraction) closes this far off

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> ExpertConfig:
        """Validate the ``expert`` section: every value a positive number, every field present."""
        known = set(cls.__dataclass_fields__)
        if not isinstance(raw, dict) or set(raw) != known:
            given = set(raw) if isinstance(raw, dict) else set()
            raise ConfigError(f"the expert section of the sim config must have exactly the keys "
                              f"{', '.join(sorted(known))} (missing: {', '.join(sorted(known - given)) or 'none'}; "
                              f"unknown: {', '.join(sorted(given - known)) or 'none'}).")
        values: dict[str, Any] = {k: require_finite(f"expert.{k}", v, positive=True)[0] for k, v in raw.items()}
        values["ik_iterations"] = int(values["ik_iterations"])
        return cls(**values)


@dataclass(frozen=True)
class SimConfig:
    """Simulator timing, camera and rendering: control rate [Hz], physics step [s], shadow map size [px],
    multisampling samples, episode limit [s]. ``substeps`` = control period / physics step."""

    control_hz: float
    sim_dt_s: float
    camera: CameraConfig
    shadow_size_px: int
    offscreen_samples: int
    expert: ExpertConfig
    max_episode_s: float

    @property
    def control_dt_s(self) -> float:
        """The control period [s]."""
        return 1.0 / self.control_hz

    @property
    def substeps(self) -> int:
        """Physics steps per control period (at least 1)."""
        return max(1, round(self.control_dt_s / self.sim_dt_s))

    @property
    def max_episode_steps(self) -> int:
        """The episode limit in control ticks."""
        return int(round(self.max_episode_s * self.control_hz))


def load_sim_config(path: Path | str | None = None) -> SimConfig:
    """Load and validate ``config/sim.yaml`` (or ``path``)."""
    path = Path(path) if path else config_path("sim.yaml")
    raw = load_yaml(path)
    try:
        cam, render, expert = raw["camera"], raw["render"], raw["expert"]
        camera = CameraConfig(
            name=str(cam["name"]),
            width_px=int(require_finite("camera.width_px", cam["width_px"], positive=True)[0]),
            height_px=int(require_finite("camera.height_px", cam["height_px"], positive=True)[0]),
            fovy_deg=require_finite("camera.fovy_deg", cam["fovy_deg"], positive=True)[0],
            pos_m=_point_m("camera.pos_m", cam["pos_m"]),
            lookat_m=_point_m("camera.lookat_m", cam["lookat_m"]),
        )
        expert_cfg = ExpertConfig.from_dict(expert)
        return SimConfig(
            control_hz=require_finite("control_hz", raw["control_hz"], positive=True)[0],
            sim_dt_s=require_finite("sim_dt_s", raw["sim_dt_s"], positive=True)[0],
            camera=camera,
            shadow_size_px=int(require_finite("render.shadow_size_px", render["shadow_size_px"], positive=True)[0]),
            offscreen_samples=int(require_finite("render.offscreen_samples", render["offscreen_samples"])[0]),
            expert=expert_cfg,
            max_episode_s=require_finite("max_episode_s", raw["max_episode_s"], positive=True)[0],
        )
    except KeyError as err:
        raise ConfigError(f"config file {path} lacks the key {err}; see the shipped config/sim.yaml.") from err
    except TypeError as err:
        raise ConfigError(f"config file {path} has a value of the wrong kind ({err}); see the shipped "
                          f"config/sim.yaml.") from err
