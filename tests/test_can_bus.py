"""The CAN bus as every node on it sees it, over real processes: the bridge serves it (socketcand), python-can's stock
socketcand client listens or sends from other processes. A receive-only listener gets every frame; the endpoint
caps its connections; the arm holds (HOST_LOST) when host heartbeats stop; an e-stop clears by a frame sequence."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import can
import numpy as np
import pytest
import zenoh

from hypergoal.can_wire import (
    CanId, Group, GroupAssembler, Heartbeat, decode_frame, encode_enable_frame, encode_estop_clear_frame,
)
from hypergoal.drivers.arm_config import load_arm_config
from hypergoal.drivers.registry import open_arm
from hypergoal.drivers.zenoh_session import open_session, query
from hypergoal.robot import load_robot
from hypergoal.wire import DropCounter, StateFlag, WireError, ZenohKeys, decode_control
from tests.bridge_fixtures import WAIT_S, BridgeProcess, wait_for, write_arm_config

MAX_CONNECTIONS = 5
MARK_ID = 0x600          # not a protocol ID: the arm counts it as unknown_id, listeners see it as any frame
MARKS = 300
HOME = np.asarray(load_robot("panda").home_rad)

#: a receive-only client in its own process: it never sends, prints "ready" at its first frame, then counts
LISTENER = r"""
import json, sys, time, can
host, port, marks_expected, mark_id = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
feedbacks_expected = 40
bus = can.Bus(interface="socketcand", channel="can0", host=host, port=port, tcp_tune=True)
marks, feedback_seqs, heartbeats, ready = [], [], [], False
deadline = time.monotonic() + 60
while (len(marks) < marks_expected or len(feedback_seqs) < feedbacks_expected) and time.monotonic() < deadline:
    msg = bus.recv(timeout=1.0)
    if msg is None:
        continue
    if not ready:
        print("ready", flush=True)
        ready = True
    if msg.arbitration_id == mark_id:
        marks.append(int.from_bytes(msg.data[:4], "little"))
    elif msg.arbitration_id == 0x185:
        feedback_seqs.append(int.from_bytes(msg.data[4:6], "little"))
    elif msg.arbitration_id == 0x701:
        heartbeats.append(int.from_bytes(msg.data[2:4], "little"))
print(json.dumps({"marks": marks, "feedback_seqs": feedback_seqs, "heartbeats": heartbeats}), flush=True)
bus.shutdown()
"""

#: a host in its own process: commands joint 1 at 50 Hz and heartbeats, steered by lines on stdin
HOST = r"""
import sys, threading, time, can, numpy as np
from hypergoal.can_wire import Group, encode_enable_frame, encode_group, encode_heartbeat_frame
from hypergoal.robot import load_robot
bus = can.Bus(interface="socketcand", channel="can0", host=sys.argv[1], port=int(sys.argv[2]), tcp_tune=True)
lock, state = threading.Lock(), {"heartbeat": True, "target": 0.0, "stop": False}
home = np.asarray(load_robot("panda").home_rad)
def send(frames):
    with lock:
        for can_id, data in frames:
            bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
def loop():
    seq = beats = 0
    next_beat = 0.0
    while not state["stop"]:
        while bus.recv(timeout=0) is not None:  # the arm's frames are not needed here; keep the socket drained
            pass
        if state["heartbeat"] and time.monotonic() >= next_beat:
            beats += 1
            send([encode_heartbeat_frame(False, beats)])
            next_beat = time.monotonic() + 0.2
        seq += 1
        target = home.copy()
        target[0] = state["target"]
        send(encode_group(Group.COMMAND, target, 1.0, seq))
        time.sleep(0.02)
send([encode_heartbeat_frame(False, 0), encode_enable_frame(True)])
threading.Thread(target=loop, daemon=True).start()
print("up", flush=True)
for line in sys.stdin:
    command, *args = line.split()
    if command == "target":
        state["target"] = float(args[0])
    elif command == "heartbeat":
        state["heartbeat"] = args[0] == "on"
    elif command == "enable":
        send([encode_enable_frame(True)])
    print("done", command, flush=True)
state["stop"] = True
"""


@pytest.fixture(scope="module")
def bridge(tmp_path_factory):
    path = write_arm_config(tmp_path_factory.mktemp("can_bus"), "can", "canbus",
                            can={"max_connections": MAX_CONNECTIONS})
    proc = BridgeProcess(path, "can").start()
    yield proc
    proc.stop()


@pytest.fixture(scope="module")
def config(bridge):
    return load_arm_config(bridge.config)


@pytest.fixture(scope="module")
def session(config):
    s = open_session(config.zenoh)
    yield s
    s.close()


def stats(session, config) -> dict:
    return query(session, ZenohKeys(config.robot_id).ctl("stats"), None, 5.0, DropCounter())


def open_bus(config) -> can.BusABC:
    return can.Bus(interface="socketcand", channel=config.can.channel, host=config.can.host, port=config.can.port,
                   tcp_tune=True)


class Watcher:
    """A receive-only python-can client in this process: the newest feedback group and arm heartbeat."""

    def __init__(self, config):
        self.bus = open_bus(config)
        self.feedback = None
        self.feedbacks = 0
        self.heartbeat: Heartbeat | None = None
        self._assembler = GroupAssembler(Group.FEEDBACK, len(HOME))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.1)
            if msg is None:
                continue
            try:
                decoded = decode_frame(msg.arbitration_id, bytes(msg.data), extended=msg.is_extended_id)
                group = self._assembler.feed(decoded)
            except WireError:
                continue
            if isinstance(decoded, Heartbeat) and decoded.from_arm:
                self.heartbeat = decoded
            elif group is not None:
                self.feedback, self.feedbacks = group, self.feedbacks + 1

    def flags(self) -> int:
        return -1 if self.feedback is None else self.feedback.flags

    def joint1(self) -> float:
        return float(self.feedback.joints_rad[0])

    def wait_feedbacks(self, count: int) -> None:
        start = self.feedbacks
        wait_for(lambda: self.feedbacks - start >= count, f"{count} feedback groups")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.bus.shutdown()


@pytest.fixture
def watcher(bridge, config):
    w = Watcher(config)
    wait_for(lambda: w.feedback is not None, "feedback at a receive-only client")
    yield w
    w.close()


def send_frames(bus: can.BusABC, frames) -> None:
    for can_id, data in frames:
        bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))


# -- a passive listener ------------------------------------------------------------------------------------------------
def test_a_receive_only_listener_gets_every_frame_on_the_bus(bridge, config, session, tmp_path):
    errors = (tmp_path / "listener.err").open("w+")   # python-can logs partial reads: never a pipe that can fill
    listener = subprocess.Popen([sys.executable, "-c", LISTENER, config.can.host, str(config.can.port), str(MARKS),
                                 str(MARK_ID)], stdout=subprocess.PIPE, stderr=errors, text=True)
    try:
        assert listener.stdout.readline().strip() == "ready", errors.read()  # it has sent nothing
        before = stats(session, config)["dropped"].get("unknown_id", 0)
        sender = open_bus(config)
        try:
            for i in range(MARKS):
                sender.send(can.Message(arbitration_id=MARK_ID, data=i.to_bytes(4, "little") + bytes(4),
                                        is_extended_id=False))
            seen = json.loads(listener.stdout.readline())
            own = []   # what the sender receives during the next 10 feedback groups
            while own.count(CanId.FB_GRIPPER) < 10 and (msg := sender.recv(timeout=1.0)) is not None:
                own.append(msg.arbitration_id)
        finally:
            sender.shutdown()
        assert listener.wait(WAIT_S) == 0, errors.read()
    finally:
        listener.kill()
        errors.close()
    assert seen["marks"] == list(range(MARKS))   # every frame another client sent, in order
    seqs, beats = seen["feedback_seqs"], seen["heartbeats"]
    assert len(seqs) >= 40 and all((b - a) % 65536 == 1 for a, b in zip(seqs, seqs[1:]))  # every feedback tick
    assert all((b - a) % 65536 == 1 for a, b in zip(beats, beats[1:]))
    assert MARK_ID not in own and CanId.FB_GRIPPER in own   # a sender gets the bus, not its own frames
    wait_for(lambda: stats(session, config)["dropped"].get("unknown_id", 0) - before == MARKS,
             "the arm to count every mark as an unknown ID")


def test_a_query_without_payload_is_answered(bridge, config, session):
    replies = list(session.get(ZenohKeys(config.robot_id).ctl("info"), timeout=5.0))
    assert len(replies) == 1 and replies[0].ok is not None
    info = decode_control(replies[0].ok.payload.to_bytes())[1]
    assert info["transport"] == "can" and len(info["joint_names"]) == len(HOME)


# -- the connection cap ------------------------------------------------------------------------------------------------
def bridge_threads(bridge) -> int:
    return len(os.listdir(f"/proc/{bridge.proc.pid}/task"))


def test_connections_beyond_the_cap_are_refused_counted_and_spawn_no_thread(bridge, config, session):
    before = stats(session, config)
    free = MAX_CONNECTIONS - before["can"]["connections"]
    buses = [open_bus(config) for _ in range(free)]
    try:
        wait_for(lambda: stats(session, config)["can"]["connections"] == MAX_CONNECTIONS, "a full bus")
        threads_full = bridge_threads(bridge)
        idle = [socket.create_connection((config.can.host, config.can.port)) for _ in range(40)]
        replies = []
        for s in idle:
            s.settimeout(WAIT_S)
            data = b""
            while chunk := s.recv(4096):  # refused: one error message, then the server closes
                data += chunk
            replies.append(data)
        threads_flooded = bridge_threads(bridge)
        for s in idle:
            s.close()
        with pytest.raises(can.CanError, match="all are in use; close one or raise can.max_connections"):
            open_bus(config)
        after = stats(session, config)
        buses.pop().shutdown()
        wait_for(lambda: stats(session, config)["can"]["connections"] == MAX_CONNECTIONS - 1, "a freed slot")
        buses.append(open_bus(config))   # a freed slot serves the next client
    finally:
        for bus in buses:
            bus.shutdown()
    assert set(replies) == {f"< error the bus serves {MAX_CONNECTIONS} connections and all are in use; close one "
                            f"or raise can.max_connections >".encode()}
    assert threads_flooded <= threads_full
    refused = after["can"]["connections_refused"] - before["can"]["connections_refused"]
    assert refused == 41 and after["dropped"]["socketcand_refused"] - before["dropped"].get("socketcand_refused", 0) == 41
    assert after["can"]["max_connections"] == MAX_CONNECTIONS


def test_a_connection_that_never_reaches_raw_mode_is_closed(bridge, config, session):
    before = stats(session, config)["dropped"].get("socketcand_handshake_timeout", 0)
    with socket.create_connection((config.can.host, config.can.port)) as s:
        s.settimeout(WAIT_S)
        assert s.recv(64) == b"< hi >"
        s.sendall(b"< open can0 >")
        assert s.recv(64) == b"< ok >"
        assert s.recv(64) == b""   # no rawmode: the server hangs up after its handshake timeout
    assert stats(session, config)["dropped"]["socketcand_handshake_timeout"] == before + 1


# -- host heartbeat loss -----------------------------------------------------------------------------------------------
class Host:
    """The HOST script in its own process."""

    def __init__(self, config, errors_path):
        self.errors = errors_path.open("w+")   # python-can logs partial reads: never a pipe that can fill
        self.proc = subprocess.Popen([sys.executable, "-c", HOST, config.can.host, str(config.can.port)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.errors, text=True)
        assert self.proc.stdout.readline().strip() == "up", self.errors.read()

    def tell(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        assert self.proc.stdout.readline().split()[:2] == ["done", line.split()[0]]

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(WAIT_S)
        self.errors.close()


def test_the_arm_holds_when_host_heartbeats_stop_until_heartbeat_and_enable_return(bridge, config, session, watcher,
                                                                                  tmp_path):
    host = Host(config, tmp_path / "host.err")
    try:
        host.tell("target 0.3")
        wait_for(lambda: watcher.joint1() > 0.1 and not watcher.flags() & StateFlag.HOLDING, "joint1 following")
        before = stats(session, config)
        host.tell("heartbeat off")   # commands go on, heartbeats stop
        wait_for(lambda: watcher.flags() & (StateFlag.HOST_LOST | StateFlag.HOLDING)
                 == StateFlag.HOST_LOST | StateFlag.HOLDING, "the arm to hold and flag HOST_LOST")
        watcher.wait_feedbacks(2)
        held_at = watcher.joint1()
        host.tell("target 0.8")
        host.tell("enable")          # ENABLE(1) without a live heartbeat: refused
        watcher.wait_feedbacks(10)
        lost = stats(session, config)
        assert watcher.joint1() == pytest.approx(held_at, abs=0.005) and watcher.flags() & StateFlag.HOST_LOST
        host.tell("heartbeat on")    # the heartbeat alone does not resume motion
        wait_for(lambda: stats(session, config)["can"]["host_alive"], "the host heartbeat back at the arm")
        watcher.wait_feedbacks(10)
        assert watcher.joint1() == pytest.approx(held_at, abs=0.005) and watcher.flags() & StateFlag.HOST_LOST
        host.tell("enable")
        wait_for(lambda: watcher.joint1() > held_at + 0.1 and not watcher.flags() & StateFlag.HOST_LOST,
                 "joint1 following again after ENABLE(1)")
    finally:
        host.close()
    wait_for(lambda: watcher.flags() & StateFlag.HOST_LOST, "HOST_LOST once the host process is gone")
    query(session, ZenohKeys(config.robot_id).ctl("reset"), {}, 5.0, DropCounter())
    wait_for(lambda: not watcher.flags() & (StateFlag.HOST_LOST | StateFlag.ESTOPPED), "HOST_LOST cleared by ctl/reset")
    assert stats(session, config)["enabled"]
    assert lost["can"]["host_heartbeat_losses"] == before["can"]["host_heartbeat_losses"] + 1
    assert lost["can"]["host_lost"] and not lost["can"]["host_alive"] and not lost["enabled"] and lost["holding"]
    assert lost["commands_received"] > before["commands_received"] + 5   # commands kept arriving, ignored
    assert lost["dropped"]["enable_without_heartbeat"] == before["dropped"].get("enable_without_heartbeat", 0) + 1


# -- clearing an e-stop over CAN ---------------------------------------------------------------------------------------
def test_an_estop_clears_over_can_only_by_its_frame_sequence(bridge, config, session, watcher):
    arm = open_arm(bridge.config)
    other = open_bus(config)   # a second node on the bus trying the sequence wrong
    arm.connect()
    try:
        arm.wait_ready(WAIT_S)
        target = HOME.copy()
        target[0] = -0.3
        wait_for(lambda: arm.send(target, 1.0) is not None and watcher.joint1() < -0.1, "joint1 moving", poll_s=0.02)
        arm.estop()
        wait_for(lambda: arm.arm_estopped, "the e-stop confirmed")
        before = stats(session, config)
        counter = watcher.heartbeat.counter
        send_frames(other, [encode_estop_clear_frame(counter)])                    # step 1 missing
        send_frames(other, [encode_enable_frame(False), encode_estop_clear_frame(counter + 1000)])  # stale counter
        wait_for(lambda: stats(session, config)["dropped"].get("estop_clear_counter", 0)
                 > before["dropped"].get("estop_clear_counter", 0), "the stale clear counted")
        refused = stats(session, config)
        send_frames(other, [encode_enable_frame(True)])   # enabling alone does not clear it
        watcher.wait_feedbacks(3)
        assert watcher.flags() & StateFlag.ESTOPPED and arm.arm_estopped
        arm.clear_arm_estop()
        wait_for(lambda: not arm.estopped and not watcher.flags() & StateFlag.ESTOPPED, "the e-stop cleared")
        cleared = stats(session, config)
        target[0] = 0.2
        wait_for(lambda: arm.send(target, 1.0) is not None and watcher.joint1() > 0.1, "joint1 moving again",
                 poll_s=0.02)
    finally:
        other.shutdown()
        arm.close()
    for reason in ("estop_clear_enabled", "estop_clear_counter"):
        assert refused["dropped"][reason] == before["dropped"].get(reason, 0) + 1, reason
    assert refused["estopped"] and not cleared["estopped"] and cleared["enabled"]
    assert cleared["can"]["estop_clears"] == before["can"]["estop_clears"] + 1


# -- a stalled arm and a reset connection --------------------------------------------------------------------------
#: how long the arm process is stopped: more than MISSED_HEARTBEATS heartbeat periods (0.6 s) [s]
STALL_S = 1.0


@pytest.fixture(scope="module")
def stall_bridge(tmp_path_factory):
    """A bridge of its own: these tests stop its process (SIGSTOP) and reset its connections."""
    proc = BridgeProcess(write_arm_config(tmp_path_factory.mktemp("can_stall"), "can", "canstall"), "can").start()
    try:
        wait_for(lambda: "serving" in proc.log() or proc.proc.poll() is not None, "the bridge to serve",
                 timeout_s=3 * WAIT_S, poll_s=0.1)
        yield proc
    finally:  # also when it never came up: no bridge outlives the test
        proc.stop()


class Sender:
    """The reference host (CanArm) commanding home at 50 Hz from a thread, as the runtime's loop does."""

    def __init__(self, arm):
        self.arm, self.sent, self.written = arm, 0, 0
        self.go, self._stop = threading.Event(), threading.Event()
        self.go.set()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            if self.go.is_set():
                self.written += self.arm.send(HOME, 1.0).written  # what the control loop counts as sent
                self.sent += 1
            self._stop.wait(0.02)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)


def _commanding_arm(bridge):
    """A connected CanArm, the commands the arm had received before it, and its Sender (started)."""
    arm = open_arm(bridge.config)
    arm.connect()
    arm.wait_ready(2 * WAIT_S)
    return arm, arm.control("stats")["commands_received"], Sender(arm)


def _all_arrived(arm, sender, before: int) -> None:
    """Every command the driver wrote has reached the arm (CanArm.commands_not_sent were never written). The counts
    are read on every poll: a send that began before ``sender.go`` was cleared is counted only once it returns."""
    expected = lambda: before + sender.sent - arm.commands_not_sent  # noqa: E731
    wait_for(lambda: arm.control("stats")["commands_received"] == expected(), "every command written at the arm",
             poll_s=0.1)


def test_a_stalled_arm_keeps_its_connection_and_gets_every_command(stall_bridge):
    """The arm process stops for 1 s while the host commands at 50 Hz: the host's link counts as lost meanwhile,
    but its connection is kept, so every command written during the stall arrives once the arm runs again, and the
    arm does not blame the host for heartbeats that waited in its own socket."""
    arm, before, sender = _commanding_arm(stall_bridge)
    try:
        time.sleep(0.3)
        os.kill(stall_bridge.proc.pid, signal.SIGSTOP)
        try:
            wait_for(lambda: not arm.link_alive, "the host to miss the arm's heartbeat", timeout_s=5)
            time.sleep(STALL_S)
        finally:
            os.kill(stall_bridge.proc.pid, signal.SIGCONT)
        wait_for(lambda: arm.link_alive, "the arm's heartbeat back")
        time.sleep(0.3)
        sender.close()
        _all_arrived(arm, sender, before)
        after = arm.control("stats")
    finally:
        sender.close()
        arm.close()
    assert arm.commands_not_sent == 0 and arm.connections == 1
    assert after["commands_received"] == before + sender.sent
    source = after["sources"][max(after["sources"], key=lambda key: int(key.rsplit(":", 1)[1]))]
    # one connection carried every command of this driver, from its first (seq 1), without a gap
    assert (source["first_seq"], source["received"], source["missing"], source["out_of_order"]) == \
        (1, sender.sent, 0, 0)
    assert after["can"]["host_heartbeat_losses"] == 0


def test_a_reset_connection_reopens_and_every_command_is_delivered_or_counted_as_not_sent(stall_bridge):
    """The arm's end of the connection is reset (``ss -K``, as a crashed socketcand or a middlebox would) while the
    arm process is stopped, so reopening it waits for the arm: the commands of that outage are not written and the
    driver counts them; every other command arrives, the old connection's and the new one's without a gap."""
    port = load_arm_config(stall_bridge.config).can.port
    arm, before, sender = _commanding_arm(stall_bridge)
    try:
        time.sleep(0.3)
        sender.go.clear()   # quiet link: nothing in flight when the connection is reset
        _all_arrived(arm, sender, before)
        os.kill(stall_bridge.proc.pid, signal.SIGSTOP)
        try:
            kill = subprocess.run(["ss", "-K", "-t", "state", "established", "src", f"127.0.0.1:{port}"],
                                  capture_output=True, text=True)
            if kill.returncode != 0 or f"127.0.0.1:{port}" not in kill.stdout:
                pytest.skip(f"ss -K cannot reset a connection here (needs root and INET_DIAG_DESTROY): {kill.stderr}")
            sender.go.set()
            wait_for(lambda: arm.commands_not_sent > 0, "a command the driver could not write", timeout_s=5)
            time.sleep(0.5)
        finally:
            os.kill(stall_bridge.proc.pid, signal.SIGCONT)
        wait_for(lambda: arm.connections == 2 and arm.link_alive, "the connection open again")
        time.sleep(0.5)
        sender.close()
        _all_arrived(arm, sender, before)
        after = arm.control("stats")
    finally:
        sender.close()
        arm.close()
    assert 0 < arm.commands_not_sent < sender.sent
    assert sender.written == sender.sent - arm.commands_not_sent  # send() says which commands were not written
    by_connection = sorted(after["sources"].items(), key=lambda item: int(item[0].rsplit(":", 1)[1]))
    sources = [counts for _, counts in by_connection[-2:]]  # this test's two connections, in order
    assert sum(s["received"] for s in sources) == sender.sent - arm.commands_not_sent
    assert [s["missing"] for s in sources] == [0, 0] and [s["out_of_order"] for s in sources] == [0, 0]
    # the new connection starts right after the commands that were not sent
    assert sources[1]["first_seq"] == sources[0]["last_seq"] + arm.commands_not_sent + 1
