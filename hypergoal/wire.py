"""The wire protocol as pure functions (bytes <-> values, no I/O); ``docs/protocol.md`` is its spec.

Zenoh payloads (this module): a 24-byte little-endian header (magic, version, kind, flags, source, sequence number,
monotonic timestamp [ns]) and a body (float32 joint vectors, raw uint8 images with their shape, UTF-8 JSON for
``ctl/*``). CAN frames live in :mod:`hypergoal.can_wire`.

Decoders raise :class:`WireError`, whose ``reason`` a receiver counts in a :class:`DropCounter` before dropping the
payload; they never let another exception out for any input bytes.
"""

from __future__ import annotations

import enum
import json
import logging
import math
import re
import struct
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from hypergoal.errors import ConfigError, HypergoalError

MAGIC = b"HGOL"
PROTOCOL_VERSION = 1
#: magic, version, kind, flags, source, seq, stamp_ns
HEADER = struct.Struct("<4sBBHIIQ")
#: height [px], width [px], channels, then the pixels row by row
IMAGE_SHAPE = struct.Struct("<HHH")
IMAGE_CHANNELS = (1, 3, 4)
SEQ_MODULO = 1 << 32
log = logging.getLogger("hypergoal.wire")


class WireError(HypergoalError):
    """A payload or frame that does not follow docs/protocol.md; the receiver counts it by ``reason`` and drops it."""

    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason


class Kind(enum.IntEnum):
    """The message kind in the header."""

    JOINT_STATE = 1     # body: float32 joint positions [rad] (J,), then the gripper opening [0, 1]
    CAMERA_IMAGE = 2    # body: IMAGE_SHAPE, then height * width * channels uint8
    JOINT_COMMAND = 3   # body: float32 joint targets [rad] (J,), then the gripper command [0, 1]
    ESTOP = 4           # body: empty
    CONTROL = 5         # body: UTF-8 JSON object (ctl/* queries and replies)


class StateFlag(enum.IntFlag):
    """Header flags of a joint state (and bits of the CAN feedback and heartbeat frames)."""

    ESTOPPED = 1   # the arm is e-stopped: it holds position and ignores commands until reset
    HOLDING = 2    # the arm holds position (no fresh command: watchdog, disabled or e-stopped)
    SIMULATED = 4  # the sender is a simulator; SUCCESS is meaningful
    SUCCESS = 8    # the simulated task reports success
    HOST_LOST = 16  # CAN: the arm lost the host's heartbeat; it holds and ignores commands until ENABLE(1)


@dataclass(frozen=True)
class Header:
    """The decoded header: kind, flags, source id (random per sending process), sequence number, stamp [ns]."""

    kind: Kind
    flags: int
    source: int
    seq: int
    stamp_ns: int


_ROBOT_ID = re.compile(r"[A-Za-z0-9_.-]+")


def check_robot_id(robot_id: str, what: str = "robot_id") -> str:
    """Return ``robot_id`` (or a camera name: ``what``) if it is one key-expression chunk (letters, digits,
    ``_ . -``), else ConfigError."""
    if not isinstance(robot_id, str) or not _ROBOT_ID.fullmatch(robot_id):
        raise ConfigError(f"{what} {robot_id!r} must be letters, digits, '_', '.' or '-' only; choose such a name.")
    return robot_id


@dataclass(frozen=True)
class ZenohKeys:
    """The key expressions of one robot, all under ``hypergoal/<robot_id>/``."""

    robot_id: str

    def __post_init__(self) -> None:
        check_robot_id(self.robot_id)

    @property
    def prefix(self) -> str:
        return f"hypergoal/{self.robot_id}"

    @property
    def state_joints(self) -> str:
        return f"{self.prefix}/state/joints"

    def camera_image(self, camera: str) -> str:
        return f"{self.prefix}/camera/{check_robot_id(camera, 'camera name')}/image"

    @property
    def cmd_joints(self) -> str:
        return f"{self.prefix}/cmd/joints"

    @property
    def cmd_estop(self) -> str:
        return f"{self.prefix}/cmd/estop"

    def ctl(self, name: str) -> str:
        """``ctl/info``, ``ctl/reset``, ``ctl/success`` or ``ctl/stats``."""
        return f"{self.prefix}/ctl/{name}"

    @property
    def alive_arm(self) -> str:
        return f"{self.prefix}/alive/arm"

    def alive_client(self, session_id: str) -> str:
        return f"{self.prefix}/alive/client/{session_id}"


def count_log_level(n: int) -> int:
    """The level at which to log the ``n``-th occurrence of a problem: WARNING for the first ten and then each
    power of ten, DEBUG for the others (a lossy link is told of at once without flooding the log)."""
    return logging.WARNING if n <= 10 or str(n).rstrip("0") == "1" else logging.DEBUG


class DropCounter:
    """Counts dropped payloads by reason and logs each drop as it happens (``count_log_level``); safe to call from
    transport threads."""

    def __init__(self) -> None:
        self._counts: dict[str, int] = {}
        self._lock = threading.Lock()

    def count(self, reason: str) -> None:
        with self._lock:
            n = self._counts[reason] = self._counts.get(reason, 0) + 1
        log.log(count_log_level(n), "dropped a payload: %s (%d so far)", reason, n)

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self._counts.values())

    def as_dict(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)


# -- Zenoh payloads ------------------------------------------------------------------------------------------------
def encode_header(kind: Kind, *, source: int, seq: int, stamp_ns: int, flags: int = 0) -> bytes:
    """The 24-byte header; ``seq`` is taken modulo 2**32."""
    try:
        return HEADER.pack(MAGIC, PROTOCOL_VERSION, kind, flags, source, seq % SEQ_MODULO, stamp_ns)
    except struct.error as err:
        raise WireError("range", f"header field out of range ({err}).") from err


def decode_header(payload: bytes) -> Header:
    """Parse and check the header of ``payload`` (magic, version, a known kind)."""
    if len(payload) < HEADER.size:
        raise WireError("short", f"payload of {len(payload)} bytes is shorter than the {HEADER.size}-byte header.")
    magic, version, kind, flags, source, seq, stamp_ns = HEADER.unpack_from(payload)
    if magic != MAGIC:
        raise WireError("magic", f"payload starts with {magic!r}, not {MAGIC!r}.")
    if version != PROTOCOL_VERSION:
        raise WireError("version", f"payload has protocol version {version}; this side speaks {PROTOCOL_VERSION}.")
    try:
        kind = Kind(kind)
    except ValueError:
        raise WireError("kind", f"payload has unknown message kind {kind}.") from None
    return Header(kind, flags, source, seq, stamp_ns)


def _expect(header: Header, kind: Kind) -> None:
    if header.kind != kind:
        raise WireError("kind", f"expected a {kind.name} payload, got {header.kind.name}.")


def encode_joints(kind: Kind, joints_rad: np.ndarray, gripper: float, *, source: int, seq: int, stamp_ns: int,
                  flags: int = 0) -> bytes:
    """A JOINT_STATE or JOINT_COMMAND payload: joints (J,) [rad] and the gripper [0, 1] as float32."""
    values = [*np.asarray(joints_rad, dtype=np.float64).tolist(), float(gripper)]
    try:
        if not all(map(math.isfinite, values)):
            raise OverflowError
        body = struct.pack(f"<{len(values)}f", *values)
    except OverflowError:
        raise WireError("non_finite", "joint values must be finite float32 numbers; hold instead of sending "
                                      "NaN.") from None
    return encode_header(kind, source=source, seq=seq, stamp_ns=stamp_ns, flags=flags) + body


def decode_joints(payload: bytes, kind: Kind, n_joints: int) -> tuple[Header, np.ndarray, float]:
    """(header, joints (n_joints,) [rad] float64, gripper [0, 1]) of a JOINT_STATE or JOINT_COMMAND payload."""
    header = decode_header(payload)
    _expect(header, kind)
    expected = HEADER.size + 4 * (n_joints + 1)
    if len(payload) != expected:
        raise WireError("length", f"{kind.name} payload has {len(payload)} bytes; {n_joints} joints take {expected}.")
    body = np.frombuffer(payload, "<f4", offset=HEADER.size).astype(np.float64)
    if not np.all(np.isfinite(body)):
        raise WireError("non_finite", f"{kind.name} payload holds NaN or infinite values.")
    return header, body[:-1], float(body[-1])


def encode_image(image: np.ndarray, *, source: int, seq: int, stamp_ns: int) -> bytes:
    """A CAMERA_IMAGE payload of an (H, W, C) uint8 image (C = 3 is RGB)."""
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in IMAGE_CHANNELS:
        raise WireError("shape", f"an image must be (H, W, C) uint8 with C in {IMAGE_CHANNELS}, got "
                                 f"{image.shape} {image.dtype}.")
    height, width, channels = image.shape
    if height > 0xFFFF or width > 0xFFFF:
        raise WireError("shape", f"an image of {height}x{width} px does not fit the 16-bit shape fields.")
    return (encode_header(Kind.CAMERA_IMAGE, source=source, seq=seq, stamp_ns=stamp_ns)
            + IMAGE_SHAPE.pack(height, width, channels) + np.ascontiguousarray(image).tobytes())


def decode_image(payload: bytes) -> tuple[Header, np.ndarray]:
    """(header, image (H, W, C) uint8, read-only) of a CAMERA_IMAGE payload."""
    header = decode_header(payload)
    _expect(header, Kind.CAMERA_IMAGE)
    start = HEADER.size + IMAGE_SHAPE.size
    if len(payload) < start:
        raise WireError("short", "CAMERA_IMAGE payload ends inside its shape fields.")
    height, width, channels = IMAGE_SHAPE.unpack_from(payload, HEADER.size)
    if channels not in IMAGE_CHANNELS:
        raise WireError("shape", f"CAMERA_IMAGE has {channels} channels; expected one of {IMAGE_CHANNELS}.")
    if len(payload) != start + height * width * channels:
        raise WireError("length", f"CAMERA_IMAGE of {height}x{width}x{channels} needs "
                                  f"{start + height * width * channels} bytes, got {len(payload)}.")
    image = np.frombuffer(payload, np.uint8, offset=start).reshape(height, width, channels)
    return header, image


def encode_estop(*, source: int, seq: int, stamp_ns: int) -> bytes:
    """An ESTOP payload (header only)."""
    return encode_header(Kind.ESTOP, source=source, seq=seq, stamp_ns=stamp_ns)


def decode_estop(payload: bytes) -> Header:
    """The header of an ESTOP payload (any body is ignored: an e-stop is honoured whatever follows)."""
    header = decode_header(payload)
    _expect(header, Kind.ESTOP)
    return header


def encode_control(message: dict[str, Any], *, source: int, seq: int, stamp_ns: int) -> bytes:
    """A CONTROL payload: the header and ``message`` as UTF-8 JSON."""
    return (encode_header(Kind.CONTROL, source=source, seq=seq, stamp_ns=stamp_ns)
            + json.dumps(message, sort_keys=True).encode())


def decode_control(payload: bytes) -> tuple[Header, dict[str, Any]]:
    """(header, JSON object) of a CONTROL payload."""
    header = decode_header(payload)
    _expect(header, Kind.CONTROL)
    try:
        message = json.loads(payload[HEADER.size:].decode())
    except (UnicodeDecodeError, ValueError) as err:
        raise WireError("json", f"CONTROL body is not UTF-8 JSON ({err}).") from None
    if not isinstance(message, dict):
        raise WireError("json", "CONTROL body must be a JSON object.")
    return header, message


# -- sequence numbers ---------------------------------------------------------------------------------------------
class SeqTracker:
    """Follows the sequence numbers of one sender, modulo ``2**bits``: counts what arrived, what is missing
    (gaps) and what came late or twice (out of order)."""

    def __init__(self, bits: int = 32):
        self.modulo = 1 << bits
        self.first: int | None = None
        self.last: int | None = None
        self.received = 0
        self.missing = 0
        self.out_of_order = 0

    def feed(self, seq: int) -> int:
        """Record ``seq``; returns how many numbers were skipped since the last one (0 when in order)."""
        self.received += 1
        if self.last is None:
            self.first = self.last = seq % self.modulo
            return 0
        delta = (seq - self.last) % self.modulo
        if delta == 0 or delta >= self.modulo // 2:
            self.out_of_order += 1
            return 0
        self.last = seq % self.modulo
        self.missing += delta - 1
        return delta - 1
