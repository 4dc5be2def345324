"""The wire codecs: byte layout as docs/protocol.md states it, round trips, cantools' decoding of the DBC against
our CAN codec, and fuzzing (malformed payloads, wrong lengths, unknown IDs are counted and dropped, never a crash)."""

import re
import struct
from pathlib import Path

import cantools
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hypergoal import can_wire as cw
from hypergoal import wire as w
from hypergoal.config import config_path

ROOT = Path(__file__).resolve().parents[1]
DBC = cantools.database.load_file(config_path("can/hypergoal.dbc"))
J = 7
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
joint_values = st.floats(-6.0, 6.0, allow_nan=False)
gripper_values = st.floats(0.0, 1.0, allow_nan=False)


# -- Zenoh payloads ----------------------------------------------------------------------------------------------------
def test_header_bytes_follow_the_spec():
    payload = w.encode_header(w.Kind.JOINT_STATE, source=0xA1B2C3D4, seq=7, stamp_ns=123456789, flags=0b0101)
    assert payload == (b"HGOL" + bytes([1, 1]) + struct.pack("<H", 5) + struct.pack("<I", 0xA1B2C3D4)
                       + struct.pack("<I", 7) + struct.pack("<Q", 123456789))
    assert w.decode_header(payload) == w.Header(w.Kind.JOINT_STATE, 5, 0xA1B2C3D4, 7, 123456789)
    assert w.decode_header(w.encode_header(w.Kind.ESTOP, source=1, seq=2**32 + 3, stamp_ns=0)).seq == 3


def test_joint_payload_round_trip_is_float32_exact():
    joints = np.array([0.1, -0.35, 2.0, -2.45, 0.0, 0.55, -2.8973])
    payload = w.encode_joints(w.Kind.JOINT_COMMAND, joints, 0.25, source=9, seq=42, stamp_ns=5)
    assert len(payload) == 24 + 4 * 8
    assert payload[24:] == np.append(joints, 0.25).astype("<f4").tobytes()
    header, got, gripper = w.decode_joints(payload, w.Kind.JOINT_COMMAND, J)
    assert (header.seq, header.source, gripper) == (42, 9, 0.25)
    np.testing.assert_array_equal(got, joints.astype(np.float32))


@pytest.mark.parametrize("mangle, reason", [
    (lambda p: p[:20], "short"), (lambda p: b"XGOL" + p[4:], "magic"), (lambda p: p[:4] + b"\x02" + p[5:], "version"),
    (lambda p: p[:5] + b"\x09" + p[6:], "kind"), (lambda p: p[:5] + b"\x03" + p[6:], "kind"),
    (lambda p: p[:-4], "length"), (lambda p: p + b"\0\0\0\0", "length"),
    (lambda p: p[:24] + np.float32(np.nan).tobytes() + p[28:], "non_finite"),
])
def test_malformed_state_payloads_name_their_reason(mangle, reason):
    good = w.encode_joints(w.Kind.JOINT_STATE, np.zeros(J), 1.0, source=1, seq=1, stamp_ns=1)
    with pytest.raises(w.WireError) as err:
        w.decode_joints(mangle(good), w.Kind.JOINT_STATE, J)
    assert err.value.reason == reason


def test_non_finite_or_float32_overflowing_commands_are_refused_at_the_sender():
    for bad in (np.nan, np.inf, 1e39):
        with pytest.raises(w.WireError, match="finite"):
            w.encode_joints(w.Kind.JOINT_COMMAND, np.full(J, bad), 0.0, source=1, seq=1, stamp_ns=1)


def test_image_round_trip_and_shape_fields():
    image = np.random.default_rng(0).integers(0, 256, (128, 96, 3), dtype=np.uint8)
    payload = w.encode_image(image, source=3, seq=11, stamp_ns=99)
    assert len(payload) == 30 + 128 * 96 * 3 and struct.unpack_from("<HHH", payload, 24) == (128, 96, 3)
    header, got = w.decode_image(payload)
    assert header.seq == 11 and got.shape == (128, 96, 3) and np.array_equal(got, image)
    with pytest.raises(w.WireError) as err:
        w.decode_image(payload[:-1])
    assert err.value.reason == "length"
    with pytest.raises(w.WireError):
        w.encode_image(image.astype(np.float32), source=3, seq=1, stamp_ns=1)


def test_control_payloads_carry_json_objects():
    header, message = w.decode_control(w.encode_control({"task": "reach", "seed": 3}, source=1, seq=0, stamp_ns=0))
    assert header.kind == w.Kind.CONTROL and message == {"task": "reach", "seed": 3}
    for body in (b"[1, 2]", b"{not json", b"\xff\xfe"):
        with pytest.raises(w.WireError) as err:
            w.decode_control(w.encode_header(w.Kind.CONTROL, source=1, seq=0, stamp_ns=0) + body)
        assert err.value.reason == "json"


def _decode_all(payload: bytes) -> None:
    w.decode_header(payload)
    for decode in (lambda p: w.decode_joints(p, w.Kind.JOINT_STATE, J),
                   lambda p: w.decode_joints(p, w.Kind.JOINT_COMMAND, J),
                   w.decode_image, w.decode_estop, w.decode_control):
        try:
            decode(payload)
        except w.WireError:
            pass


@FUZZ
@given(st.binary(max_size=200))
def test_random_bytes_are_dropped_with_a_reason_never_a_crash(payload):
    drops = w.DropCounter()
    try:
        _decode_all(payload)
    except w.WireError as err:
        drops.count(err.reason)
        assert err.reason in {"short", "magic", "version", "kind"}
    if not payload.startswith(b"HGOL"):
        assert drops.total == 1


@FUZZ
@given(st.sampled_from([w.Kind.JOINT_STATE, w.Kind.CAMERA_IMAGE, w.Kind.CONTROL]), st.integers(0, 80),
       st.binary(max_size=64), st.integers(0, 255))
def test_truncated_extended_and_corrupted_payloads_never_crash(kind, cut, tail, flip_at):
    if kind == w.Kind.JOINT_STATE:
        good = w.encode_joints(kind, np.linspace(-1, 1, J), 0.5, source=1, seq=1, stamp_ns=1)
    elif kind == w.Kind.CAMERA_IMAGE:
        good = w.encode_image(np.zeros((4, 5, 3), np.uint8), source=1, seq=1, stamp_ns=1)
    else:
        good = w.encode_control({"a": 1}, source=1, seq=1, stamp_ns=1)
    corrupted = bytearray(good[: len(good) - cut] + tail)
    if corrupted:
        corrupted[flip_at % len(corrupted)] ^= 0xFF
    for variant in (good[: len(good) - cut], good + tail, bytes(corrupted)):
        try:
            _decode_all(variant)
        except w.WireError:
            pass


def test_robot_ids_must_be_one_key_chunk():
    assert w.ZenohKeys("panda0").state_joints == "hypergoal/panda0/state/joints"
    for bad in ("", "a/b", "*", "a b", "$x"):
        with pytest.raises(w.ConfigError):
            w.ZenohKeys(bad)


# -- sequence numbers --------------------------------------------------------------------------------------------------
def test_seq_tracker_counts_gaps_reorders_and_wraps():
    t = w.SeqTracker(bits=16)
    assert [t.feed(s) for s in (65533, 65534, 65535, 0, 1)] == [0, 0, 0, 0, 0]
    assert t.feed(4) == 2 and t.missing == 2
    assert t.feed(3) == 0 and t.out_of_order == 1
    assert t.feed(4) == 0 and t.out_of_order == 2
    assert (t.first, t.last, t.received) == (65533, 4, 8)


# -- CAN ---------------------------------------------------------------------------------------------------------------
def test_can_id_table_matches_the_dbc():
    assert {m.name: m.frame_id for m in DBC.messages} == {c.name: c.value for c in cw.CanId}
    assert all(m.length == cw.CAN_DLC and not m.is_extended_frame for m in DBC.messages)


def test_protocol_doc_names_every_key_and_can_id():
    doc = (ROOT / "docs" / "protocol.md").read_text()
    for key in ("state/joints", "camera/<name>/image", "cmd/joints", "cmd/estop", "ctl/info", "ctl/reset",
                "ctl/success", "ctl/stats", "alive/arm", "alive/client/<zid>"):
        assert f"`{key}`" in doc, key
    for can_id in cw.CanId:
        assert re.search(rf"`0x{can_id.value:03X}` \| {can_id.name} \|", doc), can_id.name
    assert "48 47 4F 4C" in doc and w.MAGIC == bytes.fromhex("48474F4C") and w.HEADER.size == 24


@FUZZ
@given(st.lists(joint_values, min_size=J, max_size=J), gripper_values, st.integers(0, 2**20),
       st.integers(0, 15))
def test_can_encoder_agrees_with_cantools(joints, gripper, seq, flags):
    for group, what in ((cw.Group.COMMAND, "target"), (cw.Group.FEEDBACK, "position")):
        frames = cw.encode_group(group, np.array(joints), gripper, seq, flags)
        assert [can_id for can_id, _ in frames] == [*map(int, group.pair_ids), int(group.gripper_id)]
        decoded = {}
        for can_id, data in frames:
            decoded.update(DBC.decode_message(can_id, data))
        for i, value in enumerate(joints):
            assert decoded[f"joint{i + 1}_{what}"] == pytest.approx(value, abs=0.51e-6)
        assert decoded["joint8_" + what] == 0
        grip = "gripper_target" if group is cw.Group.COMMAND else "gripper_opening"
        assert decoded[grip] == pytest.approx(gripper, abs=0.51e-6) and decoded["seq"] == seq % 2**16
        if group is cw.Group.FEEDBACK:
            assert [decoded[n] for n in ("estopped", "holding", "simulated", "success")] == \
                   [(flags >> b) & 1 for b in range(4)]


@FUZZ
@given(st.lists(joint_values, min_size=8, max_size=8), gripper_values, st.integers(0, 65535))
def test_can_decoder_reads_what_cantools_encodes(joints, gripper, seq):
    assembler = cw.GroupAssembler(cw.Group.COMMAND, J)
    for i in range(4):
        data = DBC.encode_message(0x101 + i, {f"joint{2 * i + 1}_target": joints[2 * i],
                                              f"joint{2 * i + 2}_target": joints[2 * i + 1]})
        assert assembler.feed(cw.decode_frame(0x101 + i, data)) is None
    group = assembler.feed(cw.decode_frame(0x105, DBC.encode_message(0x105, {"gripper_target": gripper, "seq": seq})))
    np.testing.assert_allclose(group.joints_rad, joints[:J], atol=0.51e-6)
    assert group.gripper == pytest.approx(gripper, abs=0.51e-6) and group.seq == seq


def test_heartbeat_and_control_frames_decode_as_cantools_reads_them():
    can_id, data = cw.encode_heartbeat_frame(True, 70000, flags=w.StateFlag.ESTOPPED | w.StateFlag.SIMULATED)
    assert DBC.decode_message(can_id, data) == {"protocol_version": 1, "estopped": 1, "holding": 0, "simulated": 1,
                                                "success": 0, "host_lost": 0, "counter": 70000 % 2**16}
    assert cw.decode_frame(can_id, data) == cw.Heartbeat(True, 1, 5, 70000 % 2**16)
    assert DBC.decode_message(*cw.encode_enable_frame(False)) == {"enable": 0}
    assert DBC.decode_message(*cw.encode_estop_frame()) == {"estop": 1}
    assert cw.decode_frame(0x010, b"") == cw.Estop()  # an e-stop is honoured whatever its data


def test_joint_values_beyond_int32_microradians_are_refused():
    with pytest.raises(w.WireError) as err:
        cw.encode_group(cw.Group.COMMAND, np.full(J, 2200.0), 0.0, 1)
    assert err.value.reason == "range"
    with pytest.raises(w.WireError):
        cw.encode_group(cw.Group.COMMAND, np.full(J, np.nan), 0.0, 1)


def test_a_group_missing_a_joint_frame_is_dropped_and_the_next_one_applies():
    assembler = cw.GroupAssembler(cw.Group.COMMAND, J)
    frames = cw.encode_group(cw.Group.COMMAND, np.arange(J) * 0.1, 0.5, 1)
    for can_id, data in frames[:2] + frames[3:4]:   # frame 0x103 lost
        assembler.feed(cw.decode_frame(can_id, data))
    with pytest.raises(w.WireError) as err:
        assembler.feed(cw.decode_frame(*frames[-1]))
    assert err.value.reason == "incomplete"
    for can_id, data in cw.encode_group(cw.Group.COMMAND, np.ones(J), 0.0, 2):
        group = assembler.feed(cw.decode_frame(can_id, data))
    np.testing.assert_allclose(group.joints_rad, np.ones(J))
    assert group.seq == 2
    feedback = cw.encode_group(cw.Group.FEEDBACK, np.ones(J), 0.0, 3)
    assert all(assembler.feed(cw.decode_frame(*f)) is None for f in feedback)  # the other direction is ignored


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 0x1FFFFFFF), st.binary(max_size=9), st.booleans()), max_size=40))
def test_random_can_frames_are_counted_and_dropped_never_a_crash(frames):
    assembler, drops, accepted = cw.GroupAssembler(cw.Group.COMMAND, J), w.DropCounter(), 0
    for can_id, data, extended in frames:
        try:
            assembler.feed(cw.decode_frame(can_id, data, extended=extended))
            accepted += 1
        except w.WireError as err:
            drops.count(err.reason)
            assert err.reason in {"unknown_id", "length", "value", "incomplete"}
    assert accepted + drops.total == len(frames)
    unknown = sum(1 for can_id, _, ext in frames if ext or can_id not in {c.value for c in cw.CanId})
    assert drops.as_dict().get("unknown_id", 0) == unknown
