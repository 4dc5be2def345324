"""ROS 2 over Zenoh: the CDR codec and RIHS01 hashes against the ``rosbags`` typestore (an independent CDR and
type-hash implementation) and rosidl's generated constants, rmw_zenoh's attachment against Zenoh's own serializer,
and the bridge process with ``--ros2`` seen from a separate Zenoh session that decodes and encodes with rosbags only,
as a ROS 2 node on rmw_zenoh (or behind zenoh-bridge-ros2dds) would."""

from __future__ import annotations

import dataclasses
import json
import os
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh
import zenoh.ext as zext
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_typestore

from hypergoal import ros2
from hypergoal import wire as w
from hypergoal.drivers.arm_config import ZenohLink, load_arm_config
from hypergoal.drivers.zenoh_arm import ZenohArm, republish_ros2
from hypergoal.drivers.zenoh_ros2 import open_ros2_session
from hypergoal.drivers.zenoh_session import open_session
from hypergoal.errors import ConfigError, UsageError
from hypergoal.robot import load_robot
from tests.bridge_fixtures import BridgeProcess, free_port, ready_arm, wait_for, write_arm_config

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
GOAL = Path(__file__).resolve().parents[1] / "examples" / "pick_place" / "goal.png"
PANDA = load_robot("panda")
HOME = np.asarray(PANDA.home_rad)
NAMES = (*PANDA.joint_names, ros2.GRIPPER_JOINT)
#: the EXPECTED_HASH constants of rosidl_generator_c's generated ``*__description.c`` files in ROS 2 Jazzy builds
ROSIDL_HASHES = {
    "sensor_msgs/msg/JointState": "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    "sensor_msgs/msg/Image": "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
    "std_msgs/msg/Float64MultiArray": "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
    "builtin_interfaces/msg/Time": "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
}


def rosbags_msg(type_name: str, fields: dict):
    """A rosbags message from a dict shaped like ours (nested messages as dicts)."""
    cls = TYPESTORE.types[type_name]
    values = {}
    for f in ros2.MESSAGES[type_name]:
        value = fields[f.name]
        if f.type not in ros2.PRIMITIVES:
            value = [rosbags_msg(f.type, v) for v in value] if f.sequence else rosbags_msg(f.type, value)
        elif f.sequence and f.type != "string":
            value = np.asarray(np.frombuffer(value, np.uint8) if f.type == "uint8" else value,
                               dtype=ros2.PRIMITIVES[f.type][0])
        values[f.name] = value
    return cls(**values)


def as_dict(msg) -> dict:
    """A rosbags message as a dict shaped like ours (uint8 sequences as bytes)."""
    out = {}
    for f in dataclasses.fields(msg):
        if f.name == "__msgtype__":
            continue
        value = getattr(msg, f.name)
        if dataclasses.is_dataclass(value):
            value = as_dict(value)
        elif isinstance(value, list) and value and dataclasses.is_dataclass(value[0]):
            value = [as_dict(v) for v in value]
        elif isinstance(value, np.ndarray) and value.dtype == np.uint8:
            value = value.tobytes()
        out[f.name] = value
    return out


def same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    return a == b


# -- hashes, CDR, attachment (pure) ----------------------------------------------------------------------------------
def test_type_hashes_match_rosbags_and_the_rosidl_generated_constants():
    for type_name in ros2.MESSAGES:
        assert ros2.type_hash(type_name) == TYPESTORE.hash_rihs01(type_name), type_name
    for type_name, expected in ROSIDL_HASHES.items():
        assert ros2.type_hash(type_name) == expected
    assert ros2.dds_type_name(ros2.JOINT_STATE) == "sensor_msgs::msg::dds_::JointState_"


texts = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)
floats = st.lists(st.floats(allow_nan=False, width=64), max_size=9).map(np.array)
stamps = st.fixed_dictionaries({"sec": st.integers(-2**31, 2**31 - 1), "nanosec": st.integers(0, 2**32 - 1)})
headers = st.fixed_dictionaries({"stamp": stamps, "frame_id": texts})
MESSAGE_STRATEGIES = {
    ros2.JOINT_STATE: st.fixed_dictionaries({"header": headers, "name": st.lists(texts, max_size=9),
                                             "position": floats, "velocity": floats, "effort": floats}),
    ros2.IMAGE: st.fixed_dictionaries({
        "header": headers, "height": st.integers(0, 2**32 - 1), "width": st.integers(0, 2**32 - 1),
        "encoding": texts, "is_bigendian": st.integers(0, 255), "step": st.integers(0, 2**32 - 1),
        "data": st.binary(max_size=40)}),
    ros2.FLOAT64_MULTI_ARRAY: st.fixed_dictionaries({
        "layout": st.fixed_dictionaries({
            "dim": st.lists(st.fixed_dictionaries({"label": texts, "size": st.integers(0, 2**32 - 1),
                                                   "stride": st.integers(0, 2**32 - 1)}), max_size=3),
            "data_offset": st.integers(0, 2**32 - 1)}),
        "data": floats}),
    ros2.JOINT_TRAJECTORY: st.fixed_dictionaries({
        "header": headers, "joint_names": st.lists(texts, max_size=8),
        "points": st.lists(st.fixed_dictionaries({
            "positions": floats, "velocities": floats, "accelerations": floats, "effort": floats,
            "time_from_start": stamps}), max_size=3)}),
}


@pytest.mark.parametrize("type_name", list(MESSAGE_STRATEGIES))
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_cdr_is_byte_for_byte_what_rosbags_writes_and_reads(type_name, data):
    message = data.draw(MESSAGE_STRATEGIES[type_name])
    ours = ros2.encode_cdr(type_name, message)
    theirs = bytes(TYPESTORE.serialize_cdr(rosbags_msg(type_name, message), type_name))
    assert ours == theirs
    assert same(as_dict(TYPESTORE.deserialize_cdr(ours, type_name)), message)
    assert same(ros2.decode_cdr(type_name, theirs), message)


def test_big_endian_cdr_from_rosbags_decodes_too():
    message = {"layout": {"dim": [{"label": "joints", "size": 8, "stride": 8}], "data_offset": 0},
               "data": np.arange(8.0)}
    big = bytes(TYPESTORE.serialize_cdr(rosbags_msg(ros2.FLOAT64_MULTI_ARRAY, message), ros2.FLOAT64_MULTI_ARRAY,
                                        little_endian=False))
    assert big[:2] == b"\x00\x00" and same(ros2.decode_cdr(ros2.FLOAT64_MULTI_ARRAY, big), message)


@settings(max_examples=300, deadline=None)
@given(garbage=st.binary(max_size=120), type_name=st.sampled_from(list(MESSAGE_STRATEGIES)))
def test_any_bytes_decode_or_raise_wire_error_only(garbage, type_name):
    for payload in (garbage, ros2.CDR_LE + garbage):
        try:
            ros2.decode_cdr(type_name, payload)
        except w.WireError as err:
            assert err.reason == "cdr"
        if type_name in (ros2.FLOAT64_MULTI_ARRAY, ros2.JOINT_TRAJECTORY):
            try:
                ros2.decode_joint_command(type_name, payload, PANDA.joint_names)
            except w.WireError:
                pass
    try:
        ros2.decode_attachment(garbage)
    except w.WireError as err:
        assert err.reason == "ros2_attachment"


@given(seq=st.integers(-2**63, 2**63 - 1), stamp=st.integers(-2**63, 2**63 - 1), gid=st.binary(min_size=16,
                                                                                              max_size=16))
def test_the_attachment_is_zenohs_own_serialization_of_seq_stamp_and_gid(seq, stamp, gid):
    ours = ros2.encode_attachment(seq, stamp, gid)
    theirs = zext.z_serialize((zext.Int64(seq), zext.Int64(stamp), gid)).to_bytes()
    assert ours == theirs and len(ours) == 33
    assert ros2.decode_attachment(theirs) == (seq, stamp, gid)
    assert zext.z_deserialize(tuple[zext.Int64, zext.Int64, bytes], zenoh.ZBytes(ours)) == (seq, stamp, gid)


def test_key_expressions_and_liveliness_tokens_follow_rmw_zenoh_and_the_dds_bridge():
    hash_js = TYPESTORE.hash_rihs01(ros2.JOINT_STATE)
    assert ros2.rmw_topic_key(0, "/panda0/joint_states", ros2.JOINT_STATE) == \
        f"0/panda0/joint_states/sensor_msgs::msg::dds_::JointState_/{hash_js}"
    assert ros2.bridge_topic_key("/lab/arm0/joint_states") == "lab/arm0/joint_states"
    assert ros2.rmw_node_token(3, "abc", 0, "/lab/arm0", "hypergoal_arm") == \
        "@ros2_lv/3/abc/0/0/NN/%/%lab%arm0/hypergoal_arm"
    assert ros2.rmw_endpoint_token(0, "abc", 0, 2, "MS", "/panda0", "n", "/panda0/joint_command",
                                   ros2.FLOAT64_MULTI_ARRAY) == (
        "@ros2_lv/0/abc/0/2/MS/%/%panda0/n/%panda0%joint_command/std_msgs::msg::dds_::Float64MultiArray_/"
        f"{TYPESTORE.hash_rihs01(ros2.FLOAT64_MULTI_ARRAY)}/::,:,:,:,,")
    assert ros2.bridge_endpoint_token("abc", "MP", "/panda0/joint_states", ros2.JOINT_STATE) == \
        "@/abc/@ros2_lv/MP/panda0§joint_states/sensor_msgs§msg§JointState/:::"
    for token in (ros2.rmw_endpoint_token(0, "a", 0, 1, "MP", "/x", "n", "/x/y", ros2.IMAGE),
                  ros2.bridge_endpoint_token("a", "MP", "/x/y", ros2.IMAGE)):
        zenoh.KeyExpr(token)  # a valid key expression


def _trajectory(names, positions_list) -> bytes:
    points = [{"positions": np.asarray(p, float), "velocities": np.empty(0), "accelerations": np.empty(0),
               "effort": np.empty(0), "time_from_start": {"sec": 1, "nanosec": 0}} for p in positions_list]
    message = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "joint_names": list(names),
               "points": points}
    return bytes(TYPESTORE.serialize_cdr(rosbags_msg(ros2.JOINT_TRAJECTORY, message), ros2.JOINT_TRAJECTORY))


def test_joint_commands_decode_in_the_arms_joint_order_or_are_refused_with_a_reason():
    shuffled = NAMES[::-1]
    targets = dict(zip(NAMES, [0.1, 0.2, 0.3, -1.0, 0.5, 1.0, 0.7, 0.04]))
    joints, width = ros2.decode_joint_command(ros2.JOINT_TRAJECTORY, _trajectory(shuffled, [[
        targets[n] for n in shuffled]]), PANDA.joint_names)
    assert np.array_equal(joints, [0.1, 0.2, 0.3, -1.0, 0.5, 1.0, 0.7]) and width == 0.04
    cases = {"ros2_points": _trajectory(NAMES, [[0.0] * 8] * 2),
             "ros2_joint_names": _trajectory((*PANDA.joint_names, "finger"), [[0.0] * 8]),
             "ros2_length": _trajectory(NAMES, [[0.0] * 7])}
    for reason, payload in cases.items():
        with pytest.raises(w.WireError) as err:
            ros2.decode_joint_command(ros2.JOINT_TRAJECTORY, payload, PANDA.joint_names)
        assert err.value.reason == reason
    short = ros2.encode_cdr(ros2.FLOAT64_MULTI_ARRAY, {"layout": {"dim": [], "data_offset": 0}, "data": [0.0] * 7})
    with pytest.raises(w.WireError, match="takes 8"):
        ros2.decode_joint_command(ros2.FLOAT64_MULTI_ARRAY, short, PANDA.joint_names)


def test_names_ros2_refuses_are_refused_with_a_sentence(monkeypatch):
    assert ros2.check_namespace("lab/arm0") == "/lab/arm0"
    for bad in ("0arm", "arm-1", "a//b", "/a/"):
        with pytest.raises(ConfigError, match="not a ROS 2 namespace"):
            ros2.check_namespace(bad)
    monkeypatch.setenv("ROS_DOMAIN_ID", "300")
    with pytest.raises(ConfigError, match="ROS_DOMAIN_ID"):
        ros2.Ros2Topics.for_arm("panda0", "front")
    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    assert ros2.Ros2Topics.for_arm("panda0", "front").domain_id == 7
    with pytest.raises(UsageError, match="--robot zenoh"):
        republish_ros2(object(), "")
    monkeypatch.setenv("ZENOH_SESSION_CONFIG_URI", "/nonexistent/ros2_session.json5")
    with pytest.raises(ConfigError, match="fix the file or unset ZENOH_SESSION_CONFIG_URI"):
        open_ros2_session()


# -- the bridge process as a ROS 2 peer sees it ----------------------------------------------------------------------
class Ros2Bridge(BridgeProcess):
    """The bridge process with ``--ros2`` (namespace: the robot id)."""

    def start(self) -> Ros2Bridge:
        env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "ROS_DOMAIN_ID": "0"}
        with open(self.log_path, "ab") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", "zenoh",
                                          "--config", str(self.config), "--task", "reach", "--ros2"],
                                         stdout=log, stderr=subprocess.STDOUT, env=env)
        return self


class RosPeer:
    """A separate Zenoh session on the bridge's endpoint, as a ROS 2 node's: it keeps every sample of the keys it
    subscribes, and sees the liveliness tokens of both ROS 2 key spaces."""

    def __init__(self, config_path=None, *, listen: str | None = None):
        if listen is None:
            self.session = open_session(load_arm_config(config_path).zenoh)
        else:
            self.session = open_session(ZenohLink(listen, 100, 500), listen=True)
        self.samples: dict[str, list[tuple[bytes, bytes | None]]] = {}
        self.tokens: set[str] = set()
        self._declared = [self.session.liveliness().declare_subscriber(ke, self._on_token, history=True)
                          for ke in ("@ros2_lv/0/**", "@/*/@ros2_lv/**")]

    def _on_token(self, sample: zenoh.Sample) -> None:
        self.tokens.add(str(sample.key_expr))

    def subscribe(self, key: str) -> list[tuple[bytes, bytes | None]]:
        got = self.samples.setdefault(key, [])
        self._declared.append(self.session.declare_subscriber(key, lambda s: got.append(
            (s.payload.to_bytes(), None if s.attachment is None else s.attachment.to_bytes()))))
        return got

    def publisher(self, key: str) -> zenoh.Publisher:
        pub = self.session.declare_publisher(key, allowed_destination=zenoh.Locality.REMOTE)
        self._declared.append(pub)
        wait_for(lambda: pub.matching_status.matching, f"the arm's subscriber on {key}")
        return pub

    def close(self) -> None:
        for entity in reversed(self._declared):
            entity.undeclare()
        self.session.close()


def rmw_key(topic: str, type_name: str) -> str:
    """The data key an rmw_zenoh node on domain 0 uses, built from rosbags' hash (not ours)."""
    package, kind, name = type_name.split("/")
    return f"0/{topic.lstrip('/')}/{package}::{kind}::dds_::{name}_/{TYPESTORE.hash_rihs01(type_name)}"


@pytest.fixture(scope="module")
def bridge(tmp_path_factory):
    proc = Ros2Bridge(write_arm_config(tmp_path_factory.mktemp("ros2"), "zenoh", "panda0"), "zenoh").start()
    yield proc
    assert proc.stop() == 0, proc.log()


@pytest.fixture
def arm(bridge):
    yield from ready_arm(bridge)


@pytest.fixture
def peer(bridge):
    p = RosPeer(bridge.config)
    yield p
    p.close()


def test_joint_state_and_camera_reach_a_ros2_peer_as_the_native_ones_do(arm, peer):
    native_states: dict[int, tuple[np.ndarray, float]] = {}
    native_images: dict[int, np.ndarray] = {}

    def on_state(s):
        header, joints, gripper = w.decode_joints(s.payload.to_bytes(), w.Kind.JOINT_STATE, 7)
        native_states[header.seq] = (joints, gripper)

    def on_image(s):
        header, image = w.decode_image(s.payload.to_bytes())
        native_images[header.seq] = image.copy()

    peer._declared += [peer.session.declare_subscriber(arm.keys.state_joints, on_state),
                       peer.session.declare_subscriber(arm.keys.camera_image("front"), on_image)]
    states = peer.subscribe(rmw_key("/panda0/joint_states", ros2.JOINT_STATE))
    images = peer.subscribe(rmw_key("/panda0/camera/front/image_raw", ros2.IMAGE))
    bridged = peer.subscribe("panda0/joint_states")
    wait_for(lambda: len(states) >= 5 and len(images) >= 3 and len(bridged) >= 3, "ROS 2 samples")

    seqs, gids = [], set()
    for payload, attachment in list(states):
        msg = TYPESTORE.deserialize_cdr(payload, ros2.JOINT_STATE)
        seq, stamp_ns, gid = zext.z_deserialize(tuple[zext.Int64, zext.Int64, bytes], zenoh.ZBytes(attachment))
        assert tuple(msg.name) == NAMES and len(msg.velocity) == 0 and len(msg.effort) == 0
        assert abs(stamp_ns - time.time_ns()) < 30e9 and abs(msg.header.stamp.sec - time.time()) < 30
        seqs.append(seq)
        gids.add(gid)
        if seq in native_states:  # the same tick: the same values (native ones are float32)
            joints, gripper = native_states[seq]
            assert np.array_equal(msg.position[:7].astype(np.float32), joints.astype(np.float32))
            assert msg.position[7] == pytest.approx(gripper * PANDA.gripper_width_max_m, abs=1e-6)
    assert np.all(np.diff(seqs) >= 1) and len(gids) == 1 and any(s in native_states for s in seqs)
    matched = 0
    for payload, attachment in list(images):
        msg = TYPESTORE.deserialize_cdr(payload, ros2.IMAGE)
        seq = ros2.decode_attachment(attachment)[0]
        assert (msg.height, msg.width, msg.encoding, msg.step, msg.is_bigendian) == (128, 128, "rgb8", 384, 0)
        assert msg.header.frame_id == "front_optical_frame"
        if seq in native_images:
            assert np.array_equal(msg.data.reshape(128, 128, 3), native_images[seq])
            matched += 1
    assert matched >= 1
    assert all(attachment is None for _, attachment in bridged)
    assert tuple(TYPESTORE.deserialize_cdr(bridged[-1][0], ros2.JOINT_STATE).name) == NAMES

    wait_for(lambda: sum("/NN/%/%panda0/hypergoal_arm" in t for t in peer.tokens) == 1, "the node's token")
    for topic, type_name, kind in (("/panda0/joint_states", ros2.JOINT_STATE, "MP"),
                                   ("/panda0/joint_command", ros2.FLOAT64_MULTI_ARRAY, "MS")):
        dds_type = rmw_key(topic, type_name).split("/")[-2:]
        assert any(f"/{kind}/%/%panda0/hypergoal_arm/{topic.replace('/', '%')}/{'/'.join(dds_type)}/" in t
                   for t in peer.tokens), peer.tokens
        assert any(t.endswith(f"/@ros2_lv/{kind}/{topic[1:].replace('/', '§')}/{type_name.replace('/', '§')}/:::")
                   for t in peer.tokens), peer.tokens
    info = arm.control("info")
    assert info["ros2"]["namespace"] == "/panda0" and info["ros2"]["topics"]["/panda0/joint_trajectory"] == \
        ros2.JOINT_TRAJECTORY


class Repeater:
    """Publishes ``payload`` (with an rmw_zenoh attachment when ``gid`` is given) at 50 Hz until stopped."""

    def __init__(self, publisher: zenoh.Publisher, payload: bytes, gid: bytes | None):
        self._pub, self._payload, self._gid = publisher, payload, gid
        self._stop = threading.Event()
        self.seq = 0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.02):
            self.seq += 1
            attachment = None
            if self._gid is not None:
                attachment = zext.z_serialize((zext.Int64(self.seq), zext.Int64(time.time_ns()), self._gid))
            self._pub.put(self._payload, attachment=attachment)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)


def multi_array(values) -> bytes:
    message = {"layout": {"dim": [{"label": "joints", "size": len(values), "stride": len(values)}],
                          "data_offset": 0}, "data": np.asarray(values, float)}
    return bytes(TYPESTORE.serialize_cdr(rosbags_msg(ros2.FLOAT64_MULTI_ARRAY, message), ros2.FLOAT64_MULTI_ARRAY))


def settle(arm, what: str) -> np.ndarray:
    """Wait until the measured joints stop moving (no joint moves 1e-4 rad over 5 states); return them."""
    history: list[np.ndarray] = []

    def still() -> bool:
        state = arm.read_state()
        if not history or state.seq != history[-1][0]:
            history.append((state.seq, state.joint_pos_rad))
        recent = [j for _, j in history[-6:]]
        return len(recent) == 6 and np.max(np.ptp(recent, axis=0)) < 1e-4

    wait_for(still, what)
    return history[-1][1]


def test_ros2_commands_move_the_arm_counted_per_publisher(arm, peer):
    gid = bytes(range(16))
    target = HOME + np.array([0.3, 0.2, -0.2, 0.3, 0.2, -0.2, 0.4])
    repeater = Repeater(peer.publisher(rmw_key("/panda0/joint_command", ros2.FLOAT64_MULTI_ARRAY)),
                        multi_array([*target, 0.02]), gid)
    try:
        wait_for(lambda: np.allclose(arm.read_state().joint_pos_rad, target, atol=0.02), "the commanded pose")
        wait_for(lambda: abs(arm.read_state().gripper - 0.25) < 0.05, "the commanded gripper opening")
    finally:
        repeater.stop()
    source = arm.control("stats")["sources"][f"ros2:{gid.hex()}"]
    assert source["received"] >= 10 and source["first_seq"] == 1 and source["missing"] == 0

    # through zenoh-bridge-ros2dds: plain CDR on <namespace>/<topic>, joint names in any order
    names = NAMES[::-1]
    second = dict(zip(NAMES, [*HOME, 0.08]))
    repeater = Repeater(peer.publisher("panda0/joint_trajectory"), _trajectory(names, [[second[n] for n in names]]),
                        None)
    try:
        wait_for(lambda: np.allclose(arm.read_state().joint_pos_rad, HOME, atol=0.02), "the trajectory's point")
    finally:
        repeater.stop()
    assert arm.control("stats")["sources"]["ros2:panda0/joint_trajectory"]["received"] >= 10


def test_out_of_range_and_non_finite_ros2_commands_meet_the_same_checks_as_native_ones(arm, peer):
    beyond = HOME.copy()
    beyond[6] = 3.5  # past joint7's range (the Panda's 2.8973 rad)
    ros_pub = peer.publisher(rmw_key("/panda0/joint_command", ros2.FLOAT64_MULTI_ARRAY))
    repeater = Repeater(ros_pub, multi_array([*beyond, 0.08]), bytes(16))
    try:
        via_ros2 = settle(arm, "the arm at the clipped ROS 2 target")
    finally:
        repeater.stop()
    arm.reset_scene("reach", "d0", 0)
    wait_for(lambda: arm.read_state().joint_pos_rad[6] == pytest.approx(0, abs=1e-3), "the reset arm at home")
    native_pub = peer.publisher(arm.keys.cmd_joints)  # straight onto the wire: the host's own checks left out
    # under the command lease holder's source (docs/security.md): any other is refused before these checks
    repeater = Repeater(native_pub, w.encode_joints(w.Kind.JOINT_COMMAND, beyond, 1.0, source=arm.source, seq=1,
                                                    stamp_ns=time.monotonic_ns()), None)
    try:
        via_native = settle(arm, "the arm at the clipped native target")
    finally:
        repeater.stop()
    assert 2.85 < via_ros2[6] < 2.97  # held at the end of its range (docs/protocol.md §3), far from 3.5
    assert np.allclose(via_ros2, via_native, atol=2e-3)

    # non-finite: dropped as "non_finite" by the same check, natively and over ROS 2; nothing reaches the gate
    before = arm.control("stats")
    nan_native = w.encode_header(w.Kind.JOINT_COMMAND, source=5, seq=1, stamp_ns=0) + struct.pack("<8f", *[np.nan] * 8)
    native_pub.put(nan_native)
    nan_ros = beyond.copy()
    nan_ros[2] = np.inf
    ros_pub.put(multi_array([*nan_ros, 0.08]), attachment=ros2.encode_attachment(1, time.time_ns(), bytes([9] * 16)))
    ros_pub.put(multi_array([*HOME, np.nan]), attachment=ros2.encode_attachment(2, time.time_ns(), bytes([9] * 16)))
    wait_for(lambda: arm.control("stats")["dropped"].get("non_finite", 0) - before["dropped"].get("non_finite", 0)
             >= 3, "three non-finite commands dropped")
    after = arm.control("stats")
    assert after["commands_received"] == before["commands_received"]
    assert f"ros2:{bytes([9] * 16).hex()}" not in after["sources"]

    # malformed ROS 2 input of every kind: counted by reason, the arm keeps running
    bad = {"cdr": (b"\x00\x01\x00\x00\xff", None), "ros2_length": (multi_array([0.0] * 3), None),
           "ros2_attachment": (multi_array([*HOME, 0.08]), b"\x01\x02")}
    for reason, (payload, attachment) in bad.items():
        ros_pub.put(payload, attachment=attachment)
    traj_pub = peer.publisher("panda0/joint_trajectory")
    traj_pub.put(_trajectory(NAMES, [[0.0] * 8] * 2))
    for reason in (*bad, "ros2_points"):
        wait_for(lambda: arm.control("stats")["dropped"].get(reason, 0) >= 1, f"a {reason} drop")
    assert arm.control("stats")["commands_received"] == before["commands_received"]


def test_hypergoal_run_ros2_republishes_an_arm_that_does_not_speak_ros2(tmp_path):
    plain = BridgeProcess(write_arm_config(tmp_path, "zenoh", "arm1"), "zenoh").start()
    graph = f"tcp/127.0.0.1:{free_port()}"  # the ROS 2 side's Zenoh endpoint, as rmw_zenohd's would be
    peer = RosPeer(listen=graph)
    session_config = tmp_path / "ros2_session.json5"  # what an rmw_zenoh node on this host would be given
    session_config.write_text(json.dumps({
        "mode": "peer", "connect": {"endpoints": [graph]}, "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}))
    states = peer.subscribe(rmw_key("/lab/arm1/joint_states", ros2.JOINT_STATE))
    images = peer.subscribe("lab/arm1/camera/front/image_raw")
    try:
        run = subprocess.run(
            [sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(GOAL), "--robot", str(plain.config),
             "--ros2", "lab/arm1", "--max-steps", "40", "--json"],
            capture_output=True, text=True, timeout=120, env={**os.environ, "ZENOH_SESSION_CONFIG_URI":
                                                              str(session_config), "ROS_DOMAIN_ID": "0"})
        # 3: the step budget ran out, as asked (4 when this shared machine starves the loop: a stale-state stop)
        assert run.returncode in (3, 4) and '"steps"' in run.stdout, run.stderr
        assert len(states) >= 5 and len(images) >= 3, run.stderr
        seqs = [ros2.decode_attachment(attachment)[0] for _, attachment in states]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)  # the arm's own sequence numbers, in order
        msg = TYPESTORE.deserialize_cdr(states[-1][0], ros2.JOINT_STATE)
        assert tuple(msg.name) == NAMES and np.all(np.isfinite(msg.position))
        image = TYPESTORE.deserialize_cdr(images[-1][0], ros2.IMAGE)
        assert (image.height, image.width, image.encoding, len(image.data)) == (128, 128, "rgb8", 128 * 128 * 3)
        assert any("/NN/%/%lab%arm1/hypergoal_run" in t for t in peer.tokens)
    finally:
        peer.close()
        plain.stop()


def test_hypergoal_run_ros2_needs_a_zenoh_arm():
    run = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(GOAL), "--robot", "sim",
                          "--ros2"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "--robot zenoh" in run.stderr and "Traceback" not in run.stderr


def test_a_runtime_on_an_arm_that_speaks_ros2_does_not_publish_twice(bridge):
    arm = ZenohArm(load_arm_config(bridge.config))
    republish_ros2(arm, "")
    with arm:
        arm.wait_ready(20)
        assert not arm.ros2_republishing and arm.info["ros2"]["namespace"] == "/panda0"


def test_a_namespace_ros2_refuses_stops_the_bridge_with_exit_1_and_a_sentence(tmp_path):
    config = write_arm_config(tmp_path, "zenoh", "arm2")
    proc = subprocess.run([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", "zenoh", "--config",
                           str(config), "--ros2", "9lives"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "not a ROS 2 namespace" in proc.stderr and "Traceback" not in proc.stderr
