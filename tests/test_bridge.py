"""hypergoal-bridge: the command gate (watchdog, e-stop, enable) as a pure unit, the socketcand codec against
python-can's own client functions, and the bridge process: ctl/*, the watchdog, bad input of every kind."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import numpy as np
import pytest
import can
from can.interfaces.socketcand.socketcand import (
    convert_ascii_message_to_can_message,
    convert_can_message_to_ascii_message,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from hypergoal import wire as w
from hypergoal.can_wire import CanId, Group, encode_group
from hypergoal.config import load_sim_config
from hypergoal.drivers.arm import ArmError
from hypergoal.drivers.zenoh_session import open_session
from hypergoal.robot import load_robot
from hypergoal.sim_bridge.command_gate import Command, CommandGate
from hypergoal.sim_bridge.socketcand import format_frame, parse_send, split_messages
from tests.bridge_fixtures import TRANSPORTS, BridgeProcess, ready_arm, wait_for, wait_states, write_arm_config

PANDA = load_robot("panda")
HOME = np.asarray(PANDA.home_rad)
MS = 1_000_000


# -- the command gate --------------------------------------------------------------------------------------------------
def _command(seq: int, value: float, at_ms: int, source: str = "a") -> Command:
    return Command(np.full(7, value), 0.3, source, seq, at_ms * MS)


def test_gate_follows_fresh_commands_and_holds_where_the_arm_was_when_they_stop():
    gate = CommandGate(command_timeout_s=0.25)
    gate.reset(gripper=1.0)
    targets, gripper, flags = gate.decide(0, HOME)
    assert np.array_equal(targets, HOME) and gripper == 1.0 and flags == w.StateFlag.HOLDING  # nothing commanded
    gate.submit(_command(1, 0.5, at_ms=100))
    targets, gripper, flags = gate.decide(300 * MS, np.zeros(7))
    assert np.all(targets == 0.5) and gripper == 0.3 and flags == 0
    measured = np.full(7, 0.2)
    targets, gripper, flags = gate.decide(351 * MS, measured)  # 251 ms after the last command
    assert np.array_equal(targets, measured) and gripper == 0.3 and flags == w.StateFlag.HOLDING
    assert np.array_equal(gate.decide(900 * MS, np.full(7, 0.25))[0], measured)  # the hold does not creep
    gate.submit(_command(2, 0.7, at_ms=950))
    assert np.all(gate.decide(960 * MS, measured)[0] == 0.7) and gate.stats()["watchdog_holds"] == 1


def test_gate_estop_ignores_commands_until_reset_and_disable_until_enable():
    gate = CommandGate(command_timeout_s=0.25)
    gate.submit(_command(1, 0.5, at_ms=0))
    gate.estop("test")
    gate.submit(_command(2, 0.9, at_ms=10))
    targets, _, flags = gate.decide(20 * MS, np.full(7, 0.1))
    assert np.all(targets == 0.1) and flags == w.StateFlag.HOLDING | w.StateFlag.ESTOPPED
    gate.set_enabled(True, "test")
    gate.submit(_command(3, 0.9, at_ms=30))
    assert np.all(gate.decide(40 * MS, np.zeros(7))[0] == 0.1)  # enabling does not clear an e-stop
    gate.reset(gripper=1.0)
    gate.submit(_command(4, 0.8, at_ms=50))
    assert np.all(gate.decide(60 * MS, np.zeros(7))[0] == 0.8)
    gate.set_enabled(False, "test")
    gate.submit(_command(5, 0.6, at_ms=70))
    assert gate.decide(80 * MS, np.full(7, 0.4))[2] == w.StateFlag.HOLDING
    stats = gate.stats()
    assert stats["commands_received"] == 5 and stats["sources"]["a"]["last_seq"] == 5 and stats["seq_missing"] == 0


def test_gate_counts_gaps_per_sender():
    gate = CommandGate(command_timeout_s=0.25)
    for seq, source in ((1, "a"), (1, "b"), (2, "a"), (5, "a"), (2, "b"), (4, "a")):
        gate.submit(_command(seq, 0.0, at_ms=0, source=source))
    stats = gate.stats()
    assert (stats["seq_missing"], stats["out_of_order"]) == (2, 1)
    assert stats["sources"]["b"] == {"received": 2, "missing": 0, "out_of_order": 0, "first_seq": 1, "last_seq": 2}
    assert any("2 missing before seq 5" in e for e in gate.events)


# -- the socketcand codec against python-can's stock client ------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(st.integers(0, 0x7FF), st.binary(max_size=8))
def test_socketcand_frames_round_trip_through_python_cans_client_functions(can_id, data):
    text = convert_can_message_to_ascii_message(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
    buffer = bytearray(text.encode())
    (message,) = split_messages(buffer, w.DropCounter())
    assert message.split()[0] == "send" and parse_send(message.split()[1:]) == (can_id, data, False)
    parsed = convert_ascii_message_to_can_message(format_frame(can_id, data, False, 12.5).decode())
    assert (parsed.arbitration_id, bytes(parsed.data), parsed.is_extended_id, parsed.timestamp) == \
           (can_id, data, False, 12.5)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=120))
def test_socketcand_garbage_is_counted_never_a_crash(garbage):
    drops, buffer = w.DropCounter(), bytearray(garbage + b"< send 101 2 1 ff >")
    messages = split_messages(buffer, drops)
    assert len(buffer) <= 300
    for message in messages:
        try:
            parse_send(message.split()[1:])
        except w.WireError as err:
            drops.count(err.reason)
    assert "send 101 2 1 ff" in messages[-1] if messages else drops.total > 0


@pytest.mark.parametrize("args", [[], ["101"], ["101", "9"] + ["0"] * 9, ["800", "0"], ["101", "2", "1"],
                                  ["101", "1", "100"], ["zz", "0"], ["101", "-1"]])
def test_malformed_send_arguments_are_refused(args):
    with pytest.raises(w.WireError):
        parse_send(args)


# -- the bridge process ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=TRANSPORTS)
def bridge(request, tmp_path_factory):
    path = write_arm_config(tmp_path_factory.mktemp(request.param), request.param, f"brg_{request.param}")
    proc = BridgeProcess(path, request.param).start()
    yield proc
    proc.stop()


@pytest.fixture
def arm(bridge):
    yield from ready_arm(bridge)


def test_info_describes_the_robot_and_the_bridge(arm, bridge):
    info = arm.control("info")
    sim = load_sim_config()
    assert info["joint_names"] == list(PANDA.joint_names) and info["robot_id"] == arm.config.robot_id
    assert np.allclose(info["joint_lower_rad"], PANDA.joint_lower_rad) and info["protocol_version"] == 1
    assert info["cameras"] == [{"name": sim.camera.name, "height_px": sim.camera.height_px,
                                "width_px": sim.camera.width_px, "channels": 3}]
    assert info["control_hz"] == sim.control_hz and info["command_timeout_s"] == arm.config.command_timeout_s
    assert info["transport"] == bridge.transport and info["simulated"] is True


def test_the_watchdog_holds_position_when_commands_stop(arm):
    holds_before = arm.control("stats")["watchdog_holds"]
    target = HOME.copy()
    target[0] = 1.5
    for _ in range(20):
        arm.send(target, 1.0)
        time.sleep(0.015)
    assert not arm.holding
    wait_for(lambda: arm.holding, "the watchdog to hold")  # no command for command_timeout_s
    wait_states(arm, 2)
    held = arm.read_state().joint_pos_rad[0]
    wait_states(arm, 8)
    assert arm.read_state().joint_pos_rad[0] == pytest.approx(held, abs=0.005)
    assert 0.1 < held < 1.2  # it moved toward 1.5 rad and stopped well short of it
    assert arm.control("stats")["watchdog_holds"] == holds_before + 1


def test_reset_changes_the_scene_and_refuses_a_bad_one(arm):
    assert arm.reset_scene("pick_place", "d1", 5) == {"ok": True, "task": "pick_place", "difficulty": "d1", "seed": 5}
    stats = arm.control("stats")
    assert (stats["task"], stats["difficulty"], stats["seed"]) == ("pick_place", "d1", 5)
    assert arm.control("success") == {"success": False}
    with pytest.raises(ArmError, match="unknown task 'juggle'; tasks are: pick_place"):
        arm.control("reset", {"task": "juggle"})
    for seed in ("x", -1, 2.5):
        with pytest.raises(ArmError, match="seed as a non-negative integer"):
            arm.control("reset", {"seed": seed})
    wait_states(arm, 2)  # still ticking


def _zenoh_garbage(arm) -> int:
    session = open_session(arm.config.zenoh)
    try:
        publisher = session.declare_publisher(arm.keys.cmd_joints)
        wait_for(lambda: publisher.matching_status.matching, "a route for the garbage")
        good = w.encode_joints(w.Kind.JOINT_COMMAND, HOME, 1.0, source=5, seq=1, stamp_ns=1)
        nan = w.encode_header(w.Kind.JOINT_COMMAND, source=5, seq=2, stamp_ns=1) + np.full(8, np.nan, "<f4").tobytes()
        for payload in (b"", b"HGOL", b"x" * 80, good[:-4], good + b"\0", good[:5] + b"\x07" + good[6:], nan,
                        w.encode_estop(source=5, seq=1, stamp_ns=1)):
            publisher.put(payload)
        reply = next(iter(session.get(arm.keys.ctl("info"), payload=b"garbage", timeout=5)))
        assert reply.ok is None and "malformed" in w.decode_control(reply.err.payload.to_bytes())[1]["error"]
    finally:
        session.close()
    return 9


def _can_garbage(arm) -> int:
    with socket.create_connection((arm.config.can.host, arm.config.can.port), timeout=5) as sock:
        assert sock.recv(64) == b"< hi >"
        sock.sendall(b"< open can0 >")
        assert sock.recv(64) == b"< ok >"
        sock.sendall(b"< rawmode >")
        assert sock.recv(64) == b"< ok >"
        frames = encode_group(Group.COMMAND, HOME, 1.0, 1)
        lines = ["< send 123 8 0 0 0 0 0 0 0 0 >", "< send 101 2 1 2 >", "< send 1ABCDEF0 8 0 0 0 0 0 0 0 0 >",
                 "< bogus >", "< send zz >", "garbage without brackets",
                 f"< send {CanId.CMD_GRIPPER:03X} 8 {' '.join(f'{b:x}' for b in frames[-1][1])} >"]  # incomplete
        sock.sendall("".join(lines).encode())
    return 7


def test_bad_input_is_counted_and_dropped_while_the_arm_keeps_running(arm, bridge):
    before = arm.control("stats")
    sent = (_zenoh_garbage if bridge.transport == "zenoh" else _can_garbage)(arm)
    wait_for(lambda: sum(arm.control("stats")["dropped"].values()) - sum(before["dropped"].values()) == sent,
             f"{sent} drops counted")
    assert arm.control("stats")["commands_received"] == before["commands_received"]  # none became a command
    wait_states(arm, 2)
    assert bridge.proc.poll() is None
    if bridge.transport == "can":  # the bus relays the bad frames to the client too: it counts and drops them
        wait_for(lambda: arm.drops.as_dict() == {"unknown_id": 2, "length": 1}, "the client's drop counts")
    else:
        assert arm.drops.total == 0


def test_a_second_bridge_on_a_taken_port_exits_1_with_a_sentence(bridge):
    proc = subprocess.run([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", bridge.transport,
                           "--config", str(bridge.config), "--task", "reach"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert "error: " in proc.stderr and ("free the port" in proc.stderr or "holds the port" in proc.stderr)
