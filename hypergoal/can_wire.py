"""CAN frames of the wire protocol as pure functions; ``config/can/hypergoal.dbc`` describes the same frames.

Classic 8-byte frames with standard IDs. A command (host -> arm) and a feedback (arm -> host) are groups: ceil(J/2)
joint-pair frames (two int32 [µrad]) and then a gripper frame (int32 [1e-6], 16-bit sequence number, StateFlag bits)
that completes the group. This module holds the one ID table; a test checks it against the DBC.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass

import numpy as np

from hypergoal.errors import ConfigError
from hypergoal.wire import PROTOCOL_VERSION, WireError


class CanId(enum.IntEnum):
    """Standard (11-bit) identifiers; config/can/hypergoal.dbc has one message per entry, same name and ID."""

    ESTOP = 0x010            # any node -> all; honoured whatever its data
    ESTOP_CLEAR = 0x011      # host -> arm: uint16 counter of a recent arm heartbeat; step 2 of clearing an e-stop
    ENABLE = 0x020           # host -> arm: byte 0 = 1 enable, 0 disable (hold position)
    CMD_JOINTS_1_2 = 0x101   # host -> arm: joint targets, int32 [µrad] each
    CMD_JOINTS_3_4 = 0x102
    CMD_JOINTS_5_6 = 0x103
    CMD_JOINTS_7_8 = 0x104
    CMD_GRIPPER = 0x105      # host -> arm: gripper command, sequence number; completes a command
    FB_JOINTS_1_2 = 0x181    # arm -> host: measured joint positions, int32 [µrad] each
    FB_JOINTS_3_4 = 0x182
    FB_JOINTS_5_6 = 0x183
    FB_JOINTS_7_8 = 0x184
    FB_GRIPPER = 0x185       # arm -> host: gripper opening, sequence number, StateFlag bits; completes a state
    HEARTBEAT_ARM = 0x701    # arm -> host: protocol version, StateFlag bits, counter
    HEARTBEAT_HOST = 0x702   # host -> arm: protocol version, 0, counter


CAN_DLC = 8
CAN_MAX_JOINTS = 8
JOINT_LSB_RAD = 1e-6     # one int32 step of a joint value [rad]
GRIPPER_LSB = 1e-6       # one int32 step of the gripper opening fraction
CAN_SEQ_BITS = 16
#: heartbeats either side may miss before it counts the other as lost (the host: the link; the arm: the host)
MISSED_HEARTBEATS = 3
_PAIR = struct.Struct("<ii")
_GRIPPER = struct.Struct("<iHBx")      # value, seq, flags
_HEARTBEAT = struct.Struct("<BBH4x")   # version, flags, counter
_ESTOP_CLEAR = struct.Struct("<H6x")   # the arm heartbeat counter the sender saw last
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1
_CMD_PAIRS = (CanId.CMD_JOINTS_1_2, CanId.CMD_JOINTS_3_4, CanId.CMD_JOINTS_5_6, CanId.CMD_JOINTS_7_8)
_FB_PAIRS = (CanId.FB_JOINTS_1_2, CanId.FB_JOINTS_3_4, CanId.FB_JOINTS_5_6, CanId.FB_JOINTS_7_8)


class Group(enum.Enum):
    """Which way a joint group travels: commands (host -> arm) or feedback (arm -> host)."""

    COMMAND = (_CMD_PAIRS, CanId.CMD_GRIPPER)
    FEEDBACK = (_FB_PAIRS, CanId.FB_GRIPPER)

    @property
    def pair_ids(self) -> tuple[CanId, ...]:
        return self.value[0]

    @property
    def gripper_id(self) -> CanId:
        return self.value[1]


@dataclass(frozen=True)
class JointPair:
    """A joint-pair frame: values (2,) [rad] of joints 2*index+1 and 2*index+2."""

    group: Group
    index: int
    values_rad: tuple[float, float]


@dataclass(frozen=True)
class GripperFrame:
    """The frame that completes a group: gripper [0, 1], 16-bit sequence number, StateFlag bits."""

    group: Group
    gripper: float
    seq: int
    flags: int


@dataclass(frozen=True)
class Heartbeat:
    """A heartbeat of the arm (``from_arm``) or of the host: protocol version, StateFlag bits, 16-bit counter."""

    from_arm: bool
    version: int
    flags: int
    counter: int


@dataclass(frozen=True)
class Estop:
    """An e-stop frame."""


@dataclass(frozen=True)
class EstopClear:
    """Step 2 of clearing an e-stop: ``counter`` of an arm heartbeat the sender received recently."""

    counter: int


@dataclass(frozen=True)
class Enable:
    """Enable (True) or disable (False, the arm holds position) the arm."""

    enabled: bool


CanMessage = JointPair | GripperFrame | Heartbeat | Estop | EstopClear | Enable
Frame = tuple[int, bytes]

_PAIR_INDEX = {can_id: (group, i) for group in Group for i, can_id in enumerate(group.pair_ids)}
_GRIPPER_GROUP = {group.gripper_id: group for group in Group}


def _fixed_point(values: list[float], lsb: float, what: str) -> list[int]:
    """``values`` as int32 steps of ``lsb``; WireError for non-finite values and values beyond int32."""
    if not all(map(math.isfinite, values)):
        raise WireError("non_finite", f"{what} must be finite; hold instead of sending NaN.")
    steps = [round(v / lsb) for v in values]
    if not all(_INT32_MIN <= s <= _INT32_MAX for s in steps):
        raise WireError("range", f"{what} do not fit int32 at {lsb:g} per step.")
    return steps


def encode_group(group: Group, joints_rad: np.ndarray, gripper: float, seq: int, flags: int = 0) -> list[Frame]:
    """The frames of one command or feedback: ceil(J/2) joint pairs, then the gripper frame (seq modulo 2**16)."""
    values = np.asarray(joints_rad, dtype=np.float64).tolist()
    if not 0 < len(values) <= CAN_MAX_JOINTS:
        raise WireError("shape", f"CAN carries 1 to {CAN_MAX_JOINTS} joints, got {len(values)}.")
    steps = _fixed_point(values, JOINT_LSB_RAD, "joint values") + [0] * (len(values) % 2)
    (grip,) = _fixed_point([float(gripper)], GRIPPER_LSB, "the gripper value")
    frames = [(int(group.pair_ids[i]), _PAIR.pack(steps[2 * i], steps[2 * i + 1])) for i in range(len(steps) // 2)]
    frames.append((int(group.gripper_id), _GRIPPER.pack(grip, seq % (1 << CAN_SEQ_BITS), flags & 0xFF)))
    return frames


def encode_estop_frame() -> Frame:
    return int(CanId.ESTOP), bytes([1]) + bytes(CAN_DLC - 1)


def encode_estop_clear_frame(arm_heartbeat_counter: int) -> Frame:
    return int(CanId.ESTOP_CLEAR), _ESTOP_CLEAR.pack(arm_heartbeat_counter % (1 << 16))


def encode_enable_frame(enabled: bool) -> Frame:
    return int(CanId.ENABLE), bytes([1 if enabled else 0]) + bytes(CAN_DLC - 1)


def encode_heartbeat_frame(from_arm: bool, counter: int, flags: int = 0) -> Frame:
    can_id = CanId.HEARTBEAT_ARM if from_arm else CanId.HEARTBEAT_HOST
    return int(can_id), _HEARTBEAT.pack(PROTOCOL_VERSION, flags & 0xFF, counter % (1 << 16))


def decode_frame(can_id: int, data: bytes, *, extended: bool = False) -> CanMessage:
    """The message of one classic CAN frame; WireError for unknown IDs, extended IDs and wrong lengths."""
    if extended or can_id not in CanId._value2member_map_:
        raise WireError("unknown_id", f"CAN frame with {'extended ' if extended else ''}ID {can_id:#x} is not in "
                                      f"the protocol.")
    if can_id == CanId.ESTOP:
        return Estop()
    if len(data) != CAN_DLC:
        raise WireError("length", f"CAN frame {CanId(can_id).name} has {len(data)} data bytes; it needs {CAN_DLC}.")
    if can_id in _PAIR_INDEX:
        group, index = _PAIR_INDEX[can_id]
        a, b = _PAIR.unpack(data)
        return JointPair(group, index, (a * JOINT_LSB_RAD, b * JOINT_LSB_RAD))
    if can_id in _GRIPPER_GROUP:
        value, seq, flags = _GRIPPER.unpack(data)
        return GripperFrame(_GRIPPER_GROUP[can_id], value * GRIPPER_LSB, seq, flags)
    if can_id == CanId.ENABLE:
        if data[0] not in (0, 1):
            raise WireError("value", f"ENABLE byte 0 must be 0 or 1, got {data[0]}.")
        return Enable(bool(data[0]))
    if can_id == CanId.ESTOP_CLEAR:
        return EstopClear(_ESTOP_CLEAR.unpack(data)[0])
    version, flags, counter = _HEARTBEAT.unpack(data)
    return Heartbeat(can_id == CanId.HEARTBEAT_ARM, version, flags, counter)


@dataclass(frozen=True)
class JointGroup:
    """A complete command or feedback: joints (J,) [rad], gripper [0, 1], 16-bit seq, StateFlag bits."""

    joints_rad: np.ndarray
    gripper: float
    seq: int
    flags: int


class GroupAssembler:
    """Collects the joint-pair frames of one group; the gripper frame completes it.

    A gripper frame before every pair of the group has arrived since the last one raises WireError("incomplete").
    """

    def __init__(self, group: Group, n_joints: int):
        if not 0 < n_joints <= CAN_MAX_JOINTS:
            raise ConfigError(f"CAN carries 1 to {CAN_MAX_JOINTS} joints, the robot has {n_joints}; use Zenoh.")
        self.group = group
        self.n_joints = n_joints
        self._n_pairs = (n_joints + 1) // 2
        self._values = np.zeros(2 * self._n_pairs)
        self._seen = [False] * self._n_pairs

    def feed(self, message: CanMessage) -> JointGroup | None:
        """Take one decoded frame of any kind; returns the group when ``message`` completes it, else None."""
        if isinstance(message, JointPair) and message.group is self.group and message.index < self._n_pairs:
            self._values[2 * message.index: 2 * message.index + 2] = message.values_rad
            self._seen[message.index] = True
            return None
        if not (isinstance(message, GripperFrame) and message.group is self.group):
            return None
        complete = all(self._seen)
        self._seen = [False] * self._n_pairs
        if not complete:
            raise WireError("incomplete", f"{self.group.name} gripper frame {message.seq} arrived before all of "
                                          f"its joint frames; the group is dropped.")
        return JointGroup(self._values[: self.n_joints].copy(), message.gripper, message.seq, message.flags)
