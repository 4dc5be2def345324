"""Arm connection configs (``config/robots/<name>.yaml`` with a ``driver`` key): one schema (:class:`ArmFile`),
validated on load.

The arm side (``hypergoal-bridge``, or a real arm's node) reads the same file as the runtime, so both agree on the
endpoints, the robot id and every timeout.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hypergoal.config import IMAGE_SIDE_MAX_PX, config_path, load_yaml
from hypergoal.errors import ConfigError
from hypergoal.robot import RobotDescription, load_robot
from hypergoal.schema import Invalid, parse, spec
from hypergoal.wire import check_robot_id

_ENDPOINT = re.compile(r"(tcp|udp|quic|tls)/[^/\s]+:\d{1,5}")
CAMERA_SOURCES = ("zenoh", "opencv")
_SHIPPED = "config/robots/zenoh.yaml or can.yaml"


@dataclass(frozen=True)
class ZenohLink:
    """Where the arm side listens (``tcp/127.0.0.1:7447``); clients connect there and retry every
    ``retry_init_ms``, backing off to ``retry_max_ms`` [ms], while it is absent."""

    endpoint: str = spec("where the arm side listens, e.g. tcp/127.0.0.1:7447")
    retry_init_ms: int = spec("a client retries an absent arm this often [ms]", gt=0, le=60_000)
    retry_max_ms: int = spec("... backing off to this [ms]", gt=0, le=600_000)

    def check(self) -> None:
        if not _ENDPOINT.fullmatch(self.endpoint):
            raise Invalid("endpoint", f"{self.endpoint!r} must look like tcp/127.0.0.1:7447")
        if self.retry_max_ms < self.retry_init_ms:
            raise Invalid("retry_max_ms", "must be at least retry_init_ms")


@dataclass(frozen=True)
class CanBus:
    """The python-can bus: ``interface`` (``socketcand`` here, ``socketcan`` on a robot) and ``channel``;
    ``host``/``port`` only for socketcand (where the bridge serves the bus), and ``max_connections``, how many
    clients the bridge's socketcand endpoint serves at once (None where the file leaves it out)."""

    interface: str = spec("python-can interface: socketcand, or socketcan on a robot")
    channel: str = spec("bus channel, e.g. can0")
    host: str | None = spec("socketcand only: where the bridge serves the bus", default=None)
    port: int | None = spec("socketcand only: its TCP port", default=None, ge=1, le=65535)
    max_connections: int | None = spec("socketcand only: clients the bridge serves at once", default=None, ge=1,
                                       le=1024)

    def check(self) -> None:
        if self.interface == "socketcand" and (self.host is None or self.port is None):
            raise Invalid("host", "and can.port are needed for a socketcand bus")


@dataclass(frozen=True)
class CameraSettings:
    """The camera the policy sees: its ``name`` and where frames come from (``zenoh``: the arm side publishes
    them; ``opencv``: a local VideoCapture ``device`` asked for ``width_px`` x ``height_px`` at ``fps``)."""

    name: str = spec("camera name (Zenoh key camera/<name>/image)")
    source: str = spec("zenoh (the arm side publishes frames) or opencv (a local VideoCapture)", default="zenoh")
    device: int | str | None = spec("opencv only: VideoCapture index or path (default 0)", default=None)
    width_px: int | None = spec("opencv only: requested width [px]", default=None, ge=1, le=IMAGE_SIDE_MAX_PX)
    height_px: int | None = spec("opencv only: requested height [px]", default=None, ge=1, le=IMAGE_SIDE_MAX_PX)
    fps: float | None = spec("opencv only: requested frame rate [Hz]", default=None, gt=0, le=1000)

    def check(self) -> None:
        if self.source not in CAMERA_SOURCES:
            raise Invalid("source", f"{self.source!r} is unknown; sources are: {', '.join(CAMERA_SOURCES)}")


@dataclass(frozen=True)
class ArmFile:
    """An arm connection config, ``config/robots/<name>.yaml`` with a ``driver`` key. Keys it does not know are
    kept for drivers plugged in by the caller (``ArmConfig.raw``)."""

    EXTRA_KEYS = True
    driver: str = spec("driver name: zenoh, can, sim, or one plugged in by the caller",
                       pattern=r"[A-Za-z0-9_-]{1,64}")
    description: str = spec("robot description: a name under config/robots/ or a YAML path (relative to this file)")
    robot_id: str | None = spec("Zenoh keys live under hypergoal/<robot_id>/ (default: the file name)", default=None)
    ready_timeout_s: float | None = spec("startup waits this long for the arm [s]", default=None, gt=0, le=3600)
    command_timeout_s: float | None = spec("the arm side holds when no command arrived this long [s]", default=None,
                                           gt=0, le=60)
    query_timeout_s: float | None = spec("ctl/* queries over Zenoh time out after this [s]", default=None, gt=0,
                                         le=600)
    heartbeat_period_s: float | None = spec("CAN: both sides send a heartbeat this often [s]", default=None, gt=0,
                                            le=60)
    zenoh: ZenohLink | None = spec("the Zenoh link", default=None)
    can: CanBus | None = spec("the CAN bus", default=None)
    camera: CameraSettings | None = spec("the camera the policy sees", default=None)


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


def _camera(camera: CameraSettings | None, path: Path) -> CameraSettings | None:
    if camera is None:
        return None
    name = check_robot_id(camera.name, f"arm config {path}: camera.name")
    if camera.source == "zenoh":
        return CameraSettings(name, camera.source)
    return replace(camera, name=name, device=0 if camera.device is None else camera.device)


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
    doc = parse(ArmFile, raw, what=f"arm config {path}", hint=f"see the shipped {_SHIPPED}", error=ConfigError)
    description = Path(doc.description)
    if description.suffix in (".yaml", ".yml") and not description.is_absolute():
        description = path.parent / description
    return ArmConfig(
        name=path.stem, path=path, driver=doc.driver,
        robot=load_robot(description if description.suffix else doc.description),
        robot_id=check_robot_id(robot_id or doc.robot_id or path.stem),
        ready_timeout_s=doc.ready_timeout_s, command_timeout_s=doc.command_timeout_s,
        query_timeout_s=doc.query_timeout_s, heartbeat_period_s=doc.heartbeat_period_s,
        zenoh=doc.zenoh, can=doc.can, camera=_camera(doc.camera, path), raw=raw,
    )


def require(config: ArmConfig, *fields: str) -> None:
    """ConfigError naming the first of ``fields`` (ArmConfig attributes) the arm config leaves out."""
    for field in fields:
        if getattr(config, field) is None:
            raise ConfigError(f"arm config {config.path} (driver {config.driver}) needs {field}; see the shipped "
                              f"config/robots/{config.driver}.yaml.")
