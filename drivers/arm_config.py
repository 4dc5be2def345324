"""Arm connection configs (``config/robots/<name>.yaml`` with a ``driver`` key): one schema (:class:`ArmFile`),
validated on load.

The arm side (``hypergoal-bridge``, or a real arm's node) reads the same file as the runtime, so both agree on the
endpoints, the robot id and every timeout.
"""

from __future__ import annotations

import os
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
_IDENTITY = r"[a-z][a-z0-9_-]{0,31}"
CAMERA_SOURCES = ("zenoh", "opencv")
_SHIPPED = "config/robots/zenoh.yaml or can.yaml"


@dataclass(frozen=True)
class ZenohTls:
    """The link's mutual TLS (docs/security.md): the certificates in ``keys`` (made by ``hypergoal-keys init``;
    None: ``$HYPERGOAL_KEYS``, else ``~/.config/hypergoal/keys``), ``<name>.pem`` and ``<name>.key`` per identity.
    The arm side presents ``arm``; clients present ``host`` unless told otherwise. Only ``host`` may command the
    arm and reset it; any peer with a certificate from the CA may e-stop it and read it."""

    keys: str | None = spec("folder of ca.pem and the identities' .pem/.key (default: $HYPERGOAL_KEYS, else "
                            "~/.config/hypergoal/keys; relative to this file)", default=None)
    arm: str = spec("the arm's identity: its certificate's common name and file names", default="arm",
                    pattern=_IDENTITY)
    host: str = spec("the identity that may command and reset the arm", default="host", pattern=_IDENTITY)


@dataclass(frozen=True)
class ZenohLink:
    """Where the arm side listens (``tls/127.0.0.1:7447``); clients connect there and retry every
    ``retry_init_ms``, backing off to ``retry_max_ms`` [ms], while it is absent. ``tls``: the mutual TLS of a
    ``tls/`` endpoint (None: plain TCP, which only ``--insecure`` accepts from a config file)."""

    endpoint: str = spec("where the arm side listens, e.g. tls/127.0.0.1:7447")
    retry_init_ms: int = spec("a client retries an absent arm this often [ms]", gt=0, le=60_000)
    retry_max_ms: int = spec("... backing off to this [ms]", gt=0, le=600_000)
    tls: ZenohTls | None = spec("mutual TLS of a tls/ endpoint: certificates and identities", default=None)

    def check(self) -> None:
        if not _ENDPOINT.fullmatch(self.endpoint):
            raise Invalid("endpoint", f"{self.endpoint!r} must look like tls/127.0.0.1:7447")
        if self.retry_max_ms < self.retry_init_ms:
            raise Invalid("retry_max_ms", "must be at least retry_init_ms")
        if self.endpoint.startswith("tls/") and self.tls is None:
            raise Invalid("tls", "is needed for a tls/ endpoint (keys, arm, host; see config/robots/zenoh.yaml)")

    @property
    def secure(self) -> bool:
        """Whether the link is mutual TLS with access control."""
        return self.tls is not None and self.endpoint.startswith("tls/")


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


def _zenoh_link(link: ZenohLink | None, path: Path, insecure: bool) -> ZenohLink | None:
    """The link as the file gives it, ``keys`` resolved against the file's folder; with ``insecure``, plain TCP on
    the same address (no certificates, no access control); without, a plain endpoint is refused."""
    if link is None:
        return None
    if insecure:
        return replace(link, endpoint="tcp/" + link.endpoint.split("/", 1)[1], tls=None)
    if not link.secure:
        raise ConfigError(f"arm config {path}: zenoh.endpoint {link.endpoint} is unauthenticated, so anyone who "
                          f"reaches it could command the arm; use a tls/ endpoint with zenoh.tls (see the shipped "
                          f"config/robots/zenoh.yaml and docs/security.md) or pass --insecure.")
    if link.tls.keys is None:
        return link
    keys = Path(os.path.expandvars(link.tls.keys)).expanduser()
    return replace(link, tls=replace(link.tls, keys=str(keys if keys.is_absolute() else path.parent / keys)))


def load_arm_config(name_or_path: str | Path, *, robot_id: str | None = None, insecure: bool = False) -> ArmConfig:
    """Load an arm config by name (``config/robots/<name>.yaml``) or from a YAML path; ``robot_id`` overrides the
    file's. ``insecure`` (the commands' ``--insecure``): the Zenoh link as plain TCP, with no authentication."""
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
        zenoh=_zenoh_link(doc.zenoh, path, insecure), can=doc.can, camera=_camera(doc.camera, path), raw=raw,
    )


def require(config: ArmConfig, *fields: str) -> None:
    """ConfigError naming the first of ``fields`` (ArmConfig attributes) the arm config leaves out."""
    for field in fields:
        if getattr(config, field) is None:
            raise ConfigError(f"arm config {config.path} (driver {config.driver}) needs {field}; see the shipped "
                              f"config/robots/{config.driver}.yaml.")
