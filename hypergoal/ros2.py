"""ROS 2 messages over Zenoh as pure functions (bytes <-> values, no I/O); ``docs/ros2.md`` is the spec.

Three parts, each checked in ``tests/test_ros2.py`` against an implementation this project did not write:

- a CDR codec (XCDR1 as ROS 2 sends it: a 4-byte encapsulation header, then fields aligned to their size counted
  from the end of that header) driven by :data:`MESSAGES`, the field lists of the few ROS 2 types the arm speaks;
- the RIHS01 type hash of each of those types (SHA-256 over the JSON type description, REP-2011), computed from the
  same field lists;
- the names rmw_zenoh and zenoh-bridge-ros2dds use: topic key expressions, liveliness tokens, and the 33-byte
  attachment (sequence number, source timestamp, source GID) rmw_zenoh puts on every sample.

Decoders raise :class:`~hypergoal.wire.WireError` with a ``reason`` (and nothing else) for any input bytes.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

from hypergoal.errors import ConfigError
from hypergoal.wire import WireError

# -- the messages ---------------------------------------------------------------------------------------------------
JOINT_STATE = "sensor_msgs/msg/JointState"
IMAGE = "sensor_msgs/msg/Image"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
JOINT_TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
#: the gripper's entry in JointState.name and JointTrajectory.joint_names; its value is the opening width [m]
GRIPPER_JOINT = "gripper"


@dataclass(frozen=True)
class Field:
    """One field of a message: a primitive (``float64``, ``string``, ...) or a message type, maybe a sequence."""

    name: str
    type: str
    sequence: bool = False


#: the ROS 2 (Jazzy) definitions of the types the arm speaks and the types they contain, field by field
MESSAGES: dict[str, tuple[Field, ...]] = {
    "builtin_interfaces/msg/Time": (Field("sec", "int32"), Field("nanosec", "uint32")),
    "builtin_interfaces/msg/Duration": (Field("sec", "int32"), Field("nanosec", "uint32")),
    "std_msgs/msg/Header": (Field("stamp", "builtin_interfaces/msg/Time"), Field("frame_id", "string")),
    JOINT_STATE: (Field("header", "std_msgs/msg/Header"), Field("name", "string", True),
                  Field("position", "float64", True), Field("velocity", "float64", True),
                  Field("effort", "float64", True)),
    IMAGE: (Field("header", "std_msgs/msg/Header"), Field("height", "uint32"), Field("width", "uint32"),
            Field("encoding", "string"), Field("is_bigendian", "uint8"), Field("step", "uint32"),
            Field("data", "uint8", True)),
    "std_msgs/msg/MultiArrayDimension": (Field("label", "string"), Field("size", "uint32"), Field("stride", "uint32")),
    "std_msgs/msg/MultiArrayLayout": (Field("dim", "std_msgs/msg/MultiArrayDimension", True),
                                      Field("data_offset", "uint32")),
    FLOAT64_MULTI_ARRAY: (Field("layout", "std_msgs/msg/MultiArrayLayout"), Field("data", "float64", True)),
    "trajectory_msgs/msg/JointTrajectoryPoint": (
        Field("positions", "float64", True), Field("velocities", "float64", True),
        Field("accelerations", "float64", True), Field("effort", "float64", True),
        Field("time_from_start", "builtin_interfaces/msg/Duration")),
    JOINT_TRAJECTORY: (Field("header", "std_msgs/msg/Header"), Field("joint_names", "string", True),
                       Field("points", "trajectory_msgs/msg/JointTrajectoryPoint", True)),
}

#: primitive -> (struct code, FieldType id of type_description_interfaces)
PRIMITIVES: dict[str, tuple[str, int]] = {
    "int8": ("b", 2), "uint8": ("B", 3), "int16": ("h", 4), "uint16": ("H", 5), "int32": ("i", 6),
    "uint32": ("I", 7), "int64": ("q", 8), "uint64": ("Q", 9), "float32": ("f", 10), "float64": ("d", 11),
    "bool": ("?", 15), "string": ("", 17),
}
FIELD_TYPE_NESTED = 1
FIELD_TYPE_UNBOUNDED_SEQUENCE = 144  # added to the element's id
CDR_LE = b"\x00\x01\x00\x00"
CDR_BE = b"\x00\x00\x00\x00"


def _fields(type_name: str) -> tuple[Field, ...]:
    try:
        return MESSAGES[type_name]
    except KeyError:
        raise ConfigError(f"no ROS 2 message {type_name!r} here; messages are: {', '.join(MESSAGES)}.") from None


# -- RIHS01 type hashes ---------------------------------------------------------------------------------------------
def _type_id(field: Field) -> int:
    base = PRIMITIVES[field.type][1] if field.type in PRIMITIVES else FIELD_TYPE_NESTED
    return base + (FIELD_TYPE_UNBOUNDED_SEQUENCE if field.sequence else 0)


def _description(type_name: str) -> dict[str, Any]:
    return {"type_name": type_name, "fields": [
        {"name": f.name, "type": {"type_id": _type_id(f), "capacity": 0, "string_capacity": 0,
                                  "nested_type_name": "" if f.type in PRIMITIVES else f.type}}
        for f in _fields(type_name)]}


def _referenced(type_name: str) -> set[str]:
    found: set[str] = set()
    pending = [type_name]
    while pending:
        for field in _fields(pending.pop()):
            if field.type not in PRIMITIVES and field.type not in found:
                found.add(field.type)
                pending.append(field.type)
    return found


def type_hash(type_name: str) -> str:
    """``RIHS01_<64 hex>``: SHA-256 of the type description (the type and every type it references, sorted by name,
    no default values) as JSON with ``', '`` and ``': '`` separators, as rosidl computes it."""
    message = {"type_description": _description(type_name),
               "referenced_type_descriptions": [_description(t) for t in sorted(_referenced(type_name))]}
    text = json.dumps(message, separators=(", ", ": "), ensure_ascii=True, allow_nan=False)
    return "RIHS01_" + hashlib.sha256(text.encode()).hexdigest()


def dds_type_name(type_name: str) -> str:
    """``sensor_msgs/msg/JointState`` -> ``sensor_msgs::msg::dds_::JointState_`` (the type in rmw_zenoh's keys)."""
    package, kind, name = type_name.split("/")
    return f"{package}::{kind}::dds_::{name}_"


# -- CDR ------------------------------------------------------------------------------------------------------------
class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray(CDR_LE)

    def align(self, size: int) -> None:
        self.buf += bytes(-(len(self.buf) - 4) % size)

    def primitive(self, kind: str, value: Any) -> None:
        code = PRIMITIVES[kind][0]
        self.align(struct.calcsize(code))
        self.buf += struct.pack("<" + code, value)

    def string(self, text: str) -> None:
        data = text.encode()
        self.primitive("uint32", len(data) + 1)
        self.buf += data + b"\x00"


def _write(w: _Writer, type_name: str, message: dict[str, Any]) -> None:
    for field in _fields(type_name):
        value = message[field.name]
        if not field.sequence:
            if field.type == "string":
                w.string(value)
            elif field.type in PRIMITIVES:
                w.primitive(field.type, value)
            else:
                _write(w, field.type, value)
        elif field.type == "string" or field.type not in PRIMITIVES:
            w.primitive("uint32", len(value))
            for item in value:
                if field.type == "string":
                    w.string(item)
                else:
                    _write(w, field.type, item)
        else:
            data = (bytes(value) if isinstance(value, (bytes, bytearray, memoryview))
                    else np.ascontiguousarray(value, dtype="<" + PRIMITIVES[field.type][0]).tobytes())
            count = len(data) // struct.calcsize(PRIMITIVES[field.type][0])
            w.primitive("uint32", count)
            if count:  # an empty sequence adds no padding (as Fast CDR writes it)
                w.align(struct.calcsize(PRIMITIVES[field.type][0]))
                w.buf += data


def encode_cdr(type_name: str, message: dict[str, Any]) -> bytes:
    """The CDR (little-endian) bytes of ``message``: a dict with every field of ``type_name`` (nested messages as
    dicts, numeric sequences as arrays or lists, ``uint8[]`` as bytes)."""
    w = _Writer()
    try:
        _write(w, type_name, message)
    except (struct.error, KeyError, TypeError, ValueError, OverflowError) as err:
        raise WireError("cdr", f"cannot encode {type_name} ({type(err).__name__}: {err}).") from None
    return bytes(w.buf)


class _Reader:
    def __init__(self, payload: bytes):
        if len(payload) < 4 or payload[:2] not in (CDR_LE[:2], CDR_BE[:2]):
            raise WireError("cdr", "payload does not start with a CDR encapsulation header (00 01 or 00 00).")
        self.data = memoryview(payload)
        self.order = "<" if payload[:2] == CDR_LE[:2] else ">"
        self.pos = 4

    def take(self, size: int, align: int) -> memoryview:
        self.pos += -(self.pos - 4) % align
        if size < 0 or self.pos + size > len(self.data):
            raise WireError("cdr", f"CDR payload of {len(self.data)} bytes ends inside a field.")
        chunk = self.data[self.pos:self.pos + size]
        self.pos += size
        return chunk

    def primitive(self, kind: str) -> Any:
        code = PRIMITIVES[kind][0]
        size = struct.calcsize(code)
        return struct.unpack(self.order + code, self.take(size, size))[0]

    def count(self, element_size: int) -> int:
        n = self.primitive("uint32")
        if n * element_size > len(self.data) - self.pos:
            raise WireError("cdr", f"CDR sequence of {n} elements is longer than the payload.")
        return n

    def string(self) -> str:
        n = self.count(1)
        raw = bytes(self.take(n, 1))
        if n == 0:
            return ""
        if raw[-1] != 0:
            raise WireError("cdr", "CDR string is not NUL-terminated.")
        try:
            return raw[:-1].decode()
        except UnicodeDecodeError:
            raise WireError("cdr", "CDR string is not UTF-8.") from None


def _read(r: _Reader, type_name: str) -> dict[str, Any]:
    message: dict[str, Any] = {}
    for field in _fields(type_name):
        if not field.sequence:
            if field.type == "string":
                message[field.name] = r.string()
            elif field.type in PRIMITIVES:
                message[field.name] = r.primitive(field.type)
            else:
                message[field.name] = _read(r, field.type)
        elif field.type == "string":
            message[field.name] = [r.string() for _ in range(r.count(4))]
        elif field.type not in PRIMITIVES:
            message[field.name] = [_read(r, field.type) for _ in range(r.count(1))]
        else:
            code = PRIMITIVES[field.type][0]
            size = struct.calcsize(code)
            n = r.count(size)
            chunk = r.take(n * size, size) if n else memoryview(b"")
            message[field.name] = (bytes(chunk) if field.type == "uint8"
                                   else np.frombuffer(chunk, r.order + code).astype(code))
    return message


def decode_cdr(type_name: str, payload: bytes) -> dict[str, Any]:
    """The fields of a CDR-encoded ``type_name`` (either byte order; trailing padding ignored): nested messages as
    dicts, numeric sequences as numpy arrays, ``uint8[]`` as bytes."""
    try:
        return _read(_Reader(bytes(payload)), type_name)
    except (struct.error, ValueError, OverflowError, MemoryError) as err:
        raise WireError("cdr", f"{type_name} payload is malformed ({type(err).__name__}).") from None


# -- the arm's messages ---------------------------------------------------------------------------------------------
def _stamp(stamp_ns: int) -> dict[str, Any]:
    return {"stamp": {"sec": stamp_ns // 1_000_000_000, "nanosec": stamp_ns % 1_000_000_000}}


def encode_joint_state(joint_names: tuple[str, ...], joints_rad: np.ndarray, gripper_width_m: float,
                       stamp_ns: int) -> bytes:
    """A JointState: the arm joints (J,) [rad] in ``joint_names`` order, then :data:`GRIPPER_JOINT` (opening width
    [m]); ``stamp_ns`` on the wall clock (ROS time); velocity and effort empty (not measured)."""
    position = np.append(np.asarray(joints_rad, dtype=np.float64), float(gripper_width_m))
    empty = np.empty(0)
    return encode_cdr(JOINT_STATE, {"header": {**_stamp(stamp_ns), "frame_id": ""},
                                    "name": [*joint_names, GRIPPER_JOINT], "position": position,
                                    "velocity": empty, "effort": empty})


IMAGE_ENCODINGS = {1: "mono8", 3: "rgb8", 4: "rgba8"}


def encode_image(image: np.ndarray, stamp_ns: int, frame_id: str) -> bytes:
    """An Image of an (H, W, C) uint8 frame (C = 3: ``rgb8``), rows ``W * C`` bytes apart."""
    height, width, channels = image.shape
    return encode_cdr(IMAGE, {"header": {**_stamp(stamp_ns), "frame_id": frame_id}, "height": height,
                              "width": width, "encoding": IMAGE_ENCODINGS[channels], "is_bigendian": 0,
                              "step": width * channels, "data": np.ascontiguousarray(image, np.uint8).data})


def decode_joint_command(type_name: str, payload: bytes, joint_names: tuple[str, ...]) -> tuple[np.ndarray, float]:
    """(joint targets (J,) [rad] in ``joint_names`` order, gripper opening width [m]) of a Float64MultiArray
    (``data``: the J targets, then the gripper; layout ignored) or a JointTrajectory with exactly one point whose
    ``joint_names`` are the arm's joints and :data:`GRIPPER_JOINT` in any order (``time_from_start`` ignored: the
    arm follows the newest command). Values are not checked here: the arm's own checks apply to them."""
    message = decode_cdr(type_name, payload)
    wanted = (*joint_names, GRIPPER_JOINT)
    if type_name == FLOAT64_MULTI_ARRAY:
        values = message["data"]
        if len(values) != len(wanted):
            raise WireError("ros2_length", f"Float64MultiArray holds {len(values)} values; this arm takes "
                                           f"{len(wanted)} ({len(joint_names)} joints [rad], then the gripper [m]).")
    elif type_name == JOINT_TRAJECTORY:
        names, points = message["joint_names"], message["points"]
        if len(points) != 1:
            raise WireError("ros2_points", f"JointTrajectory has {len(points)} points; send exactly one.")
        if sorted(names) != sorted(wanted):
            raise WireError("ros2_joint_names", f"JointTrajectory names {names}; it must name each of "
                                                f"{list(wanted)} once.")
        positions = points[0]["positions"]
        if len(positions) != len(names):
            raise WireError("ros2_length", f"JointTrajectory point has {len(positions)} positions for "
                                           f"{len(names)} joint names.")
        values = positions[[names.index(n) for n in wanted]]
    else:
        raise ConfigError(f"the arm takes commands as {FLOAT64_MULTI_ARRAY} or {JOINT_TRAJECTORY}, not {type_name}.")
    return np.asarray(values[:-1], dtype=np.float64), float(values[-1])


# -- names and key expressions --------------------------------------------------------------------------------------
_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: rmw_zenoh's default QoS (reliable, volatile, keep last 10) as its liveliness tokens write it: defaults left empty
DEFAULT_QOS = "::,:,:,:,,"
ENCLAVE = "/"
#: zenoh-bridge-ros2dds writes '/' inside a liveliness chunk as this character
BRIDGE_SLASH = "\u00a7"
MAX_DOMAIN_ID = 232


def check_namespace(namespace: str) -> str:
    """``/panda0`` from ``panda0`` or ``/panda0``: a ROS 2 namespace of name tokens (letters, digits, ``_``, not
    starting with a digit) joined by ``/``; ConfigError otherwise."""
    full = namespace if namespace.startswith("/") else "/" + namespace
    if not all(_NAME_TOKEN.fullmatch(token) for token in full[1:].split("/")):
        raise ConfigError(f"{namespace!r} is not a ROS 2 namespace (letters, digits and '_' between '/', no token "
                          f"starting with a digit); pass one to --ros2, e.g. --ros2 /arm0.")
    return full


def domain_id_from_env() -> int:
    """``ROS_DOMAIN_ID`` (0 when unset), as every ROS 2 node reads it; ConfigError when it is not 0-232."""
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip() or "0"
    if not raw.isdigit() or int(raw) > MAX_DOMAIN_ID:
        raise ConfigError(f"ROS_DOMAIN_ID={raw!r} is not a ROS 2 domain id; set it to an integer 0-{MAX_DOMAIN_ID} "
                          f"or unset it.")
    return int(raw)


@dataclass(frozen=True)
class Ros2Topics:
    """The arm's ROS 2 topics under ``namespace`` (``/panda0``) on ``domain_id``, its camera named ``camera``."""

    namespace: str
    domain_id: int
    camera: str

    @property
    def joint_states(self) -> str:
        return f"{self.namespace}/joint_states"

    @property
    def image(self) -> str:
        return f"{self.namespace}/camera/{self.camera}/image_raw"

    @property
    def joint_command(self) -> str:
        return f"{self.namespace}/joint_command"

    @property
    def joint_trajectory(self) -> str:
        return f"{self.namespace}/joint_trajectory"

    @classmethod
    def for_arm(cls, namespace: str, camera: str) -> Ros2Topics:
        """The topics under ``namespace`` (checked, '/' added in front) on the domain of ``ROS_DOMAIN_ID``."""
        full = check_namespace(namespace)
        if not _NAME_TOKEN.fullmatch(camera):
            raise ConfigError(f"camera name {camera!r} is not a ROS 2 name token (letters, digits, '_'); rename the "
                              f"camera in the arm config to publish it over ROS 2.")
        return cls(full, domain_id_from_env(), camera)

    def as_dict(self) -> dict[str, Any]:
        """For ``ctl/info``: the namespace, the domain and each topic with its type."""
        return {"namespace": self.namespace, "domain_id": self.domain_id, "topics": {
            self.joint_states: JOINT_STATE, self.image: IMAGE, self.joint_command: FLOAT64_MULTI_ARRAY,
            self.joint_trajectory: JOINT_TRAJECTORY}}


def _mangle(name: str) -> str:
    return name.replace("/", "%")


def rmw_topic_key(domain_id: int, topic: str, type_name: str) -> str:
    """rmw_zenoh's key of a topic: ``<domain>/<topic without its leading '/'>/<DDS type>/<RIHS01 hash>``."""
    return f"{domain_id}/{topic.strip('/')}/{dds_type_name(type_name)}/{type_hash(type_name)}"


def bridge_topic_key(topic: str) -> str:
    """zenoh-bridge-ros2dds's key of a topic (bridge namespace ``/``): the topic without its leading ``/``."""
    return topic.strip("/")


def rmw_node_token(domain_id: int, zid: str, node_id: int, namespace: str, node: str) -> str:
    """rmw_zenoh's liveliness token of a node: ``@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<ns>/<node>``,
    '/' written as '%'."""
    return (f"@ros2_lv/{domain_id}/{zid}/{node_id}/{node_id}/NN/{_mangle(ENCLAVE)}/{_mangle(namespace)}/"
            f"{_mangle(node)}")


def rmw_endpoint_token(domain_id: int, zid: str, node_id: int, entity_id: int, kind: str, namespace: str, node: str,
                       topic: str, type_name: str) -> str:
    """rmw_zenoh's liveliness token of a publisher (``kind`` MP) or subscription (MS): the node's fields, then the
    topic, DDS type, type hash and QoS."""
    return (f"@ros2_lv/{domain_id}/{zid}/{node_id}/{entity_id}/{kind}/{_mangle(ENCLAVE)}/{_mangle(namespace)}/"
            f"{_mangle(node)}/{_mangle(topic)}/{_mangle(dds_type_name(type_name))}/{type_hash(type_name)}/"
            f"{DEFAULT_QOS}")


def bridge_endpoint_token(zid: str, kind: str, topic: str, type_name: str) -> str:
    """zenoh-bridge-ros2dds's announcement of a publisher (MP) or subscriber (MS), default QoS:
    ``@/<zid>/@ros2_lv/<kind>/<key, '/' as '§'>/<type, '/' as '§'>/:::``."""
    key = bridge_topic_key(topic).replace("/", BRIDGE_SLASH)
    return f"@/{zid}/@ros2_lv/{kind}/{key}/{type_name.replace('/', BRIDGE_SLASH)}/:::"


# -- rmw_zenoh's attachment -----------------------------------------------------------------------------------------
#: int64 sequence number, int64 source timestamp [ns, wall clock], GID as a Zenoh-serialized sequence: its length
#: (VLE, one byte: 16) and 16 bytes
ATTACHMENT = struct.Struct("<qqB16s")
GID_SIZE = 16


def entity_gid(token: str) -> bytes:
    """A 16-byte GID for the entity whose liveliness token is ``token`` (unique per token, stable for it)."""
    return hashlib.sha256(token.encode()).digest()[:GID_SIZE]


def encode_attachment(seq: int, stamp_ns: int, gid: bytes) -> bytes:
    """The attachment rmw_zenoh expects on a sample: ``seq`` (+1 per sample of a publisher, from 1), the send time
    [ns since the epoch] and the publisher's GID."""
    return ATTACHMENT.pack(seq, stamp_ns, GID_SIZE, gid)


def decode_attachment(attachment: bytes) -> tuple[int, int, bytes]:
    """(sequence number, source timestamp [ns], GID) of an rmw_zenoh attachment (later fields ignored)."""
    if len(attachment) < ATTACHMENT.size:
        raise WireError("ros2_attachment", f"attachment of {len(attachment)} bytes is shorter than rmw_zenoh's "
                                           f"{ATTACHMENT.size}.")
    seq, stamp_ns, length, gid = ATTACHMENT.unpack_from(attachment)
    if length != GID_SIZE:
        raise WireError("ros2_attachment", f"attachment GID has {length} bytes, not {GID_SIZE}.")
    return seq, stamp_ns, gid


def width_to_fraction(width_m: float, width_max_m: float) -> float:
    """Gripper opening width [m] -> fraction [0, 1] (not clipped: the arm's own checks see the value as sent)."""
    return width_m / width_max_m
