"""Arm connection configs (``config/robots/<name>.yaml`` with a ``driver`` key), typed and validated on load.

The arm side (``hypergoal-bridge``, or a real arm's node) reads the same file as the runtime, so both agree on the
endpoints, the robot id and every timeout.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypergoal.config import config_path, load_yaml, require_finite
from hypergoal.errors import ConfigError
from hypergoal.robot import RobotDescription, load_robot
from hypergoal.wire import check_robot_id

_ENDPOINT = re.compile(r"(tcp|udp|quic|tls)/[^/\s]+:\d{1,5}")
CAMERA_SOURCES = ("zenoh", "opencv")


@dataclass(frozen=True)
class ZenohLink:
    """Where the arm side listens (``tcp/127.0.0.1:7447``); clients connect there and retry every
    ``retry_init_ms``, backing off to ``retry_max_ms`` [ms], while it is absent."""

    endpoint: str
    retry_init_ms: int
    retry_max_ms: int


@dataclass(frozen=True)
class CanBus:
    """The python-can bus: ``interface`` (``socketcand`` here, ``socketcan`` on a robot) and ``channel``;
    ``host``/``port`` only for socketcand (where the bridge serves the bus), and ``max_connections``, how many
    clients the bridge's socketcand endpoint serves at once (None where the file leaves it out)."""

    interface: str
    channel: str
    host: str | None
    port: int | None
    max_connections: int | None = None


@dataclass(frozen=True)
class CameraSettings:
    """The camera the policy sees: its ``name`` and where frames come from (``zenoh``: the arm side publishes
    them; ``opencv``: a local VideoCapture ``device`` asked for ``width_px`` x ``height_px`` at ``fps``)."""

    name: str
    source: str
    device: int | str | None = None
    width_px: int | None = None
    height_px: int | None = None
    fps: float | None = None


@dataclass(frozen=True)
class ArmConfig:
    """One arm as the runtime reaches it. Timeouts [s]: ``ready_timeout_s`` (startup wait), ``command_timeout_s``
    (the arm side holds position when commands stop this long), ``query_timeout_s`` (``ctl/*``),
    ``heartbeat_period_s`` (CAN); None where the file leaves them out (the drivers that need one say so).
    ``raw`` is the whole YAML mapping, for drivers plugged in by the caller."""

    name: str
    path: Path
    driver: str
    robot: RobotDescription
    robot_id: str
    ready_timeout_s: float | None
    command_timeout_s: float | None
    query_timeout_s: float | None
    heartbeat_period_s: float | None
    zenoh: ZenohLink | None
    can: CanBus | None
    camera: CameraSettings | None
    raw: Mapping[str, Any]


def arm_config_names() -> list[str]:
    """The names of the shipped arm configs (the YAML files under config/robots/ that name a driver)."""
    return sorted(p.stem for p in config_path("robots").glob("*.yaml") if "driver" in load_yaml(p))


def _section(raw: Mapping[str, Any], key: str, path: Path) -> Mapping[str, Any] | None:
    value = raw.get(key)
    if value is not None and not isinstance(value, dict):
        raise ConfigError(f"arm config {path}: {key} must be a mapping; see config/robots/{key}.yaml.")
    return value


def _positive(raw: Mapping[str, Any], key: str, path: Path) -> float:
    if key not in raw:
        raise ConfigError(f"arm config {path} lacks {key}; see the shipped config/robots/zenoh.yaml.")
    return require_finite(key, raw[key], positive=True)[0]


def _optional(raw: Mapping[str, Any], key: str) -> float | None:
    return None if raw.get(key) is None else require_finite(key, raw[key], positive=True)[0]


def _zenoh(raw: Mapping[str, Any] | None, path: Path) -> ZenohLink | None:
    if raw is None:
        return None
    endpoint = str(raw.get("endpoint", ""))
    if not _ENDPOINT.fullmatch(endpoint):
        raise ConfigError(f"arm config {path}: zenoh.endpoint {endpoint!r} must look like tcp/127.0.0.1:7447.")
    init_ms, max_ms = (int(_positive(raw, k, path)) for k in ("retry_init_ms", "retry_max_ms"))
    if max_ms < init_ms:
        raise ConfigError(f"arm config {path}: zenoh.retry_max_ms must be at least retry_init_ms.")
    return ZenohLink(endpoint, init_ms, max_ms)


def _can(raw: Mapping[str, Any] | None, path: Path) -> CanBus | None:
    if raw is None:
        return None
    try:
        interface, channel = str(raw["interface"]), str(raw["channel"])
    except KeyError as err:
        raise ConfigError(f"arm config {path}: the can section lacks {err}; see config/robots/can.yaml.") from err
    host, port = raw.get("host"), raw.get("port")
    if interface == "socketcand":
        if host is None or port is None:
            raise ConfigError(f"arm config {path}: a socketcand bus needs can.host and can.port.")
        port = int(require_finite("can.port", port, positive=True)[0])
    cap = raw.get("max_connections")
    if cap is not None and (not isinstance(cap, int) or isinstance(cap, bool) or cap < 1):
        raise ConfigError(f"arm config {path}: can.max_connections must be a whole number of at least 1, got "
                          f"{cap!r}.")
    return CanBus(interface, channel, None if host is None else str(host), port, cap)


def _camera(raw: Mapping[str, Any] | None, path: Path) -> CameraSettings | None:
    if raw is None:
        return None
    source = str(raw.get("source", "zenoh"))
    if source not in CAMERA_SOURCES:
        raise ConfigError(f"arm config {path}: camera.source {source!r} is unknown; sources are: "
                          f"{', '.join(CAMERA_SOURCES)}.")
    name = check_robot_id(str(raw.get("name", "")), f"arm config {path}: camera.name")
    if source == "zenoh":
        return CameraSettings(name, source)
    width, height = (None if (v := _optional(raw, k)) is None else int(v) for k in ("width_px", "height_px"))
    return CameraSettings(name, source, raw.get("device", 0), width, height, _optional(raw, "fps"))


def load_arm_config(name_or_path: str | Path, *, robot_id: str | None = None) -> ArmConfig:
    """Load an arm config by name (``config/robots/<name>.yaml``) or from a YAML path; ``robot_id`` overrides the
    file's."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = config_path(f"robots/{name_or_path}.yaml")
        if not path.exists():
            raise ConfigError(f"no arm named {name_or_path!r}; arms are: {', '.join(arm_config_names())}.")
    raw = load_yaml(path)
    if "driver" not in raw or "description" not in raw:
        raise ConfigError(f"{path} is not an arm config (it needs the keys driver and description); arms are: "
                          f"{', '.join(arm_config_names())}.")
    description = Path(str(raw["description"]))
    if description.suffix in (".yaml", ".yml") and not description.is_absolute():
        description = path.parent / description
    return ArmConfig(
        name=path.stem, path=path, driver=str(raw["driver"]),
        robot=load_robot(description if description.suffix else str(raw["description"])),
        robot_id=check_robot_id(robot_id or str(raw.get("robot_id", path.stem))),
        ready_timeout_s=_optional(raw, "ready_timeout_s"),
        command_timeout_s=_optional(raw, "command_timeout_s"),
        query_timeout_s=_optional(raw, "query_timeout_s"),
        heartbeat_period_s=_optional(raw, "heartbeat_period_s"),
        zenoh=_zenoh(_section(raw, "zenoh", path), path),
        can=_can(_section(raw, "can", path), path),
        camera=_camera(_section(raw, "camera", path), path),
        raw=raw,
    )


def require(config: ArmConfig, *fields: str) -> None:
    """ConfigError naming the first of ``fields`` (ArmConfig attributes) the arm config leaves out."""
    for field in fields:
        if getattr(config, field) is None:
            raise ConfigError(f"arm config {config.path} (driver {config.driver}) needs {field}; see the shipped "
                              f"config/robots/{config.driver}.yaml.")
