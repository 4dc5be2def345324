"""The YAML files under ``config/``: one source of truth for every number, each file one typed schema.

``sim.yaml`` (:class:`SimFile`), ``runtime.yaml`` (:class:`RuntimeSettings`), ``tasks.yaml`` (:class:`TasksFile`)
and ``randomize.yaml`` (:class:`RandomizeFile`) are read here; robot descriptions (``hypergoal.robot``) and arm
configs (``hypergoal.drivers.arm_config``) next to their code. Each schema is also written as JSON Schema into ``docs/schemas/`` (``docs/schemas/make_schemas.py``).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from hypergoal.errors import ConfigError
from hypergoal.schema import Invalid, parse, spec


def _config_dir() -> Path:
    # The repository's top-level config/ folder is installed as the data package hypergoal._config.
    spec = importlib.util.find_spec("hypergoal._config")
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError("the hypergoal config files are not installed; reinstall with pip install -e .")
    return Path(list(spec.submodule_search_locations)[0])


CONFIG_DIR = _config_dir()
#: the largest image side a camera, a bundle or a goal image may have [px]
IMAGE_SIDE_MAX_PX = 4096
#: a config file larger than this is refused unread [bytes]
CONFIG_MAX_BYTES = 1 << 20
#: the fastest control rate a config, a bundle or a run may ask for [Hz]
MAX_RATE_HZ = 1000.0


def config_path(relative: str) -> Path:
    """Path of a file under the installed ``config/`` folder (shipped as package data)."""
    return CONFIG_DIR / relative


def load_yaml(path: Path | str) -> dict[str, Any]:
    """Read a YAML mapping, with a clear error when the file is missing, too large, unreadable or not a mapping."""
    path = Path(path)
    try:
        if path.stat().st_size > CONFIG_MAX_BYTES:
            raise ConfigError(f"config file {path} is larger than {CONFIG_MAX_BYTES >> 20} MiB, far more than a "
                              f"config; check the path.")
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"cannot read config file {path} ({err.strerror or err}); check the path.") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path} is not UTF-8 text; give a YAML file.") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        where = getattr(err, "problem_mark", None)
        at = f" at line {where.line + 1}" if where is not None else ""
        raise ConfigError(f"config file {path} is not valid YAML{at} ({getattr(err, 'problem', None) or 'syntax'}); "
                          f"fix its syntax.") from None
    except RecursionError:
        raise ConfigError(f"config file {path} nests too deeply to be a config; fix it.") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping at its top level.")
    return data


@dataclass(frozen=True)
class CameraConfig:
    """The fixed front camera: image size [px], vertical field of view [deg], position and look-at point in the
    world frame [m]."""

    name: str = spec("camera name (Zenoh key camera/<name>/image)", pattern=r"[A-Za-z0-9_-]{1,64}")
    width_px: int = spec("image width [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    height_px: int = spec("image height [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    fovy_deg: float = spec("vertical field of view [deg]", gt=0, lt=180)
    pos_m: tuple[float, float, float] = spec("camera position, world frame [m]")
    lookat_m: tuple[float, float, float] = spec("point the camera looks at, world frame [m]")


@dataclass(frozen=True)
class ExpertConfig:
    """Scripted-expert motion parameters (see ``sim_bridge/expert.py``)."""

    speed_m_s: float = spec("carrot speed along the waypoint path [m/s]", gt=0)
    accel_m_s2: float = spec("ramp of the carrot speed at start and end of a move [m/s^2]", gt=0)
    blend_radius_m: float = spec("corners of the waypoint path are rounded with this radius [m]", gt=0)
    ik_damping: float = spec("damped least squares: lambda added to J J^T as lambda^2 I", gt=0)
    ik_iterations: int = spec("IK iterations per control tick", ge=1, le=1000)
    settle_s: float = spec("the arm holds home this long at the end [s]", gt=0)
    grasp_dwell_s: float = spec("the gripper closes while the hand is still this long [s]", gt=0)
    release_dwell_s: float = spec("the hand stays still this long after letting go [s]", gt=0)
    place_approach_m: float = spec("last stretch above a placement, servoed on the measured object [m]", gt=0)
    place_speed_m_s: float = spec("speed over that stretch [m/s]", gt=0)
    place_tolerance_m: float = spec("the object is let go once it is this close to its goal [m]", gt=0)
    place_max_s: float = spec("... or after this long [s]", gt=0)
    noise_above_m: float = spec("DART noise only while the hand's target is this high above the table [m]", gt=0)
    miss_offset_m: float = spec("a demonstrated missed grasp closes this far off the object [m]", gt=0)


@dataclass(frozen=True)
class RenderConfig:
    """Offscreen rendering."""

    shadow_size_px: int = spec("shadow map size [px]", ge=1, le=16384)
    offscreen_samples: int = spec("multisampling samples of the offscreen buffer; 0 = off", ge=0, le=16)


@dataclass(frozen=True)
class SimFile:
    """``config/sim.yaml``: the simulated tabletop's timing, camera, rendering and scripted experts."""

    control_hz: float = spec("joint targets are applied once per control tick [Hz]", gt=0, le=MAX_RATE_HZ)
    sim_dt_s: float = spec("physics step [s]", gt=0, le=0.1)
    camera: CameraConfig = spec("the fixed front camera")
    render: RenderConfig = spec("offscreen rendering")
    expert: ExpertConfig = spec("scripted experts")
    max_episode_s: float = spec("an expert episode is cut off after this much simulated time [s]", gt=0)

    def check(self) -> None:
        if self.sim_dt_s > 1.0 / self.control_hz:
            raise Invalid("sim_dt_s", f"must be at most the control period 1/control_hz = {1 / self.control_hz:g} s")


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


def load_config_file(cls: type, path: Path | str, shipped: str) -> Any:
    """The YAML file at ``path`` parsed into the schema dataclass ``cls``, or a ConfigError naming the key;
    ``shipped`` names the shipped file to compare with."""
    path = Path(path)
    return parse(cls, load_yaml(path), what=f"config file {path}", hint=f"see the shipped {shipped}",
                 error=ConfigError)


def load_sim_config(path: Path | str | None = None) -> SimConfig:
    """Load and validate ``config/sim.yaml`` (or ``path``)."""
    doc = load_config_file(SimFile, path or config_path("sim.yaml"), "config/sim.yaml")
    return SimConfig(control_hz=doc.control_hz, sim_dt_s=doc.sim_dt_s, camera=doc.camera,
                     shadow_size_px=doc.render.shadow_size_px, offscreen_samples=doc.render.offscreen_samples,
                     expert=doc.expert, max_episode_s=doc.max_episode_s)


@dataclass(frozen=True)
class CameraCheckSettings:
    """``camera_check`` of ``config/runtime.yaml``: how hypergoal-run's camera health monitor judges the live frames
    against the bundle's ``camera`` statistics (docs/runtime.md)."""

    first_ticks: int = spec("every frame of the run's first this many ticks is checked", ge=1, le=10_000)
    period_s: float = spec("after those, one frame this often [s]", gt=0, le=3600)
    brightness_tolerance: float = spec("a channel mean may lie this fraction beyond the accepted range before the "
                                       "frame counts as too dark or overexposed", ge=0, le=10)
    saturated_tolerance: float = spec("the share of saturated pixels may exceed the accepted high by this much "
                                      "before the frame counts as overexposed", ge=0, le=1)
    sharpness_tolerance: float = spec("the sharpness may fall this fraction below the accepted low before the "
                                      "frame counts as blurred", ge=0, lt=1)
    frozen_s: float = spec("new frames with the same bytes for this long [s] make a frozen camera", gt=0, le=3600)
    frozen_frames_min: int = spec("and for at least this many frames (more than the bundle's training camera "
                                  "ever repeated)", ge=2, le=100_000)
    frozen_motion_rad: float = spec("... while a measured joint moved by more than this [rad] (a still scene in the "
                                    "simulator renders identical frames; a moving arm never does)", ge=0, le=1)


@dataclass(frozen=True)
class RuntimeSettings:
    """``config/runtime.yaml``: the control loop's timeouts [s] and the safety filter's margins. The control rate
    comes from the bundle's manifest unless ``hypergoal-run --rate-hz`` overrides it."""

    ready_timeout_s: float = spec("startup: the arm must be alive and have sent a state and a frame by then",
                                  gt=0, le=3600)
    obs_timeout_s: float = spec("a state or frame older than this is stale: the arm holds position", gt=0, le=60)
    stop_timeout_s: float = spec("stale this long: stop with exit code 4", gt=0, le=600)
    episode_timeout_s: float = spec("no goal by then: exit code 3 (--max-steps overrides)", gt=0, le=86400)
    max_step_fraction: float = spec("max |target - measured| per tick = fraction x velocity limit x period",
                                    gt=0, le=10)
    joint_limit_margin_rad: float = spec("targets stay this far inside the joint limits [rad]", ge=0, le=0.5)
    feedback_speed_fraction: float = spec("a measured joint moving faster than fraction x velocity limit: stop "
                                          "(exit code 4)", gt=0, le=100)
    tracking_error_max_steps: float = spec("a measured joint further than this many max steps from its last "
                                           "command: stop (exit code 4)", gt=0, le=100)
    camera_check: CameraCheckSettings = spec("the camera health monitor's thresholds (hypergoal-run --camera-check)")

    def check(self) -> None:
        if self.stop_timeout_s < self.obs_timeout_s:
            raise Invalid("stop_timeout_s", f"must be at least obs_timeout_s ({self.obs_timeout_s:g} s)")


def load_runtime_settings(path: Path | str | None = None) -> RuntimeSettings:
    """Load and validate ``config/runtime.yaml`` (or ``path``)."""
    return load_config_file(RuntimeSettings, path or config_path("runtime.yaml"), "config/runtime.yaml")


@dataclass(frozen=True)
class DifficultyLevel:
    """Scene randomisation of one difficulty level."""

    position_jitter_m: float = spec("nominal positions jittered uniformly by +- this in x and y [m]", ge=0, le=1)
    yaw_jitter_rad: float = spec("yaws jittered by +- this [rad]", ge=0, le=3.1416)
    mirror_layout: bool = spec("the left/right arrangement of the two candidates is also drawn")


@dataclass(frozen=True)
class TabletopSettings:
    """The tabletop task's goal mixture (``sim_bridge/tasks/tabletop.py``)."""

    goal_mixture: dict[str, float] = spec(
        "goal kind (pick_place, stack, sweep, drawer) -> relative weight of drawing it; a kind left out is never "
        "drawn", pattern=r"pick_place|stack|sweep|drawer", min_items=1, items_ge=0)

    def check(self) -> None:
        if not sum(self.goal_mixture.values()) > 0:
            raise Invalid("goal_mixture", f"must give some kind a weight above 0, got {dict(self.goal_mixture)}")


@dataclass(frozen=True)
class TasksFile:
    """``config/tasks.yaml``: scene randomisation per difficulty (as MimicGen's D0/D1/D2)."""

    difficulties: dict[str, DifficultyLevel] = spec("name -> level", pattern=r"d[0-9]{1,2}", min_items=1)
    min_separation_m: float = spec("minimal distance between object centres after jitter [m]", gt=0, le=1)
    tabletop: TabletopSettings = spec("the tabletop task (one scene, a mixture of goals)")


def load_tasks_config(path: Path | str | None = None) -> TasksFile:
    """Load and validate ``config/tasks.yaml`` (or ``path``)."""
    return load_config_file(TasksFile, path or config_path("tasks.yaml"), "config/tasks.yaml")


#: the table textures the scene is compiled with (``sim_bridge/scene.py`` builds them); ``plain`` is none, the
#: table's own colour
TABLE_TEXTURES = ("plain", "mottled", "speckle", "grid", "checker")
TableTexture = Literal["plain", "mottled", "speckle", "grid", "checker"]


@dataclass(frozen=True)
class LightRanges:
    """Per-episode ranges of the scene's lights (the key and fill lights and the headlight)."""

    yaw_rad: float = spec("the lights turn about the vertical through the table centre by +- this [rad]", ge=0,
                          le=3.1416)
    pitch_rad: float = spec("... and tilt about the horizontal y axis through it by +- this [rad]", ge=0, le=0.5)
    intensity_gain: tuple[float, float] = spec("the key and fill lights' diffuse intensity gain [lo, hi]",
                                               items_ge=0)
    headlight_gain: tuple[float, float] = spec("the headlight's ambient and diffuse gain [lo, hi]", items_ge=0)
    colour_temperature: float = spec("every light's red is scaled by 1 + t and its blue by 1 - t, t drawn from +- "
                                     "this (warmer or cooler light)", ge=0, le=0.5)

    def check(self) -> None:
        for name in ("intensity_gain", "headlight_gain"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise Invalid(name, f"must be [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")


@dataclass(frozen=True)
class TableRanges:
    """Per-episode table look: one of the compiled textures and a colour around the table's own."""

    textures: tuple[TableTexture, ...] = spec(f"textures drawn from, uniformly ({', '.join(TABLE_TEXTURES)})",
                                              min_items=1, max_items=len(TABLE_TEXTURES))
    value_gain: tuple[float, float] = spec("the table colour's brightness gain [lo, hi]", items_ge=0)
    saturation_gain: tuple[float, float] = spec("the table colour's saturation gain [lo, hi] (0: grey, 1: as "
                                                "compiled)", items_ge=0)

    def check(self) -> None:
        for name in ("value_gain", "saturation_gain"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise Invalid(name, f"must be [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
        if self.saturation_gain[1] > 2:
            raise Invalid("saturation_gain", f"must be at most 2, got {self.saturation_gain[1]:g}")


@dataclass(frozen=True)
class CameraRanges:
    """Per-episode camera pose offset, uniform per axis."""

    pos_m: float = spec("position offset bound per axis [m]", ge=0, le=0.1)
    rot_rad: float = spec("rotation bound per axis-angle component [rad]", ge=0, le=0.2)


@dataclass(frozen=True)
class RandomizeLevel:
    """One level of ``config/randomize.yaml``: what each episode's scene draws, and within which ranges."""

    light: LightRanges = spec("the lights")
    table: TableRanges = spec("the table")
    camera: CameraRanges = spec("the camera pose")

    def is_identity(self) -> bool:
        """Whether every draw of this level leaves the scene as compiled."""
        light, table, cam = self.light, self.table, self.camera
        return (light.yaw_rad == light.pitch_rad == light.colour_temperature == 0
                and light.intensity_gain == light.headlight_gain == table.value_gain == table.saturation_gain
                == (1.0, 1.0) and table.textures == ("plain",) and cam.pos_m == cam.rot_rad == 0)


@dataclass(frozen=True)
class RandomizeFile:
    """``config/randomize.yaml``: the scene randomisation levels of ``hypergoal-collect --randomize`` and
    ``hypergoal-sim goal --randomize``; ``none`` must leave the scene as compiled."""

    levels: dict[str, RandomizeLevel] = spec("name -> level", pattern=r"[a-z][a-z0-9_]{0,31}", min_items=1)

    def check(self) -> None:
        if "none" not in self.levels or not self.levels["none"].is_identity():
            raise Invalid("levels", "must hold a level none that leaves the scene as compiled (zero ranges, gains "
                                    "[1, 1], textures [plain])")


def load_randomize_config(path: Path | str | None = None) -> RandomizeFile:
    """Load and validate ``config/randomize.yaml`` (or ``path``)."""
    return load_config_file(RandomizeFile, path or config_path("randomize.yaml"), "config/randomize.yaml")


def schema_documents() -> dict[str, tuple[type, str]]:
    """docs/schemas/ file name -> (schema dataclass, title) of the config files this module reads."""
    return {"sim.schema.json": (SimFile, "hypergoal config/sim.yaml"),
            "runtime.schema.json": (RuntimeSettings, "hypergoal config/runtime.yaml"),
            "tasks.schema.json": (TasksFile, "hypergoal config/tasks.yaml"),
            "randomize.schema.json": (RandomizeFile, "hypergoal config/randomize.yaml")}
