"""CanArm: joint state and commands on a CAN bus (python-can), frames from Zenoh or a local OpenCV camera.

A reader thread owns the bus: it opens it (for socketcand only once the endpoint accepts connections, so a client
started before the arm waits instead of failing), sends the host heartbeat and ENABLE, decodes every frame,
assembles feedback groups into states, and notes the arm's heartbeat and e-stops. When no arm heartbeat arrived for
MISSED_HEARTBEATS periods the link counts as lost (``link_alive``), but a socketcand connection is kept: frames
written while the arm is silent (a stalled arm, a slow link) are still delivered when it reads again. The
connection is closed and opened again (handshake, heartbeat and ENABLE(1) sent again) only when the arm's end closed
or reset it. ``send`` only encodes and writes five frames; a command that cannot be written (the connection is
down or closed by the arm) is not sent, and is counted in ``commands_not_sent`` and logged.
:meth:`CanArm.clear_arm_estop` sends the frame sequence that clears an e-stop.
"""

from __future__ import annotations

import logging
import select
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import can
import numpy as np

from hypergoal.can_wire import (
    CAN_SEQ_BITS, GRIPPER_LSB, JOINT_LSB_RAD, MISSED_HEARTBEATS, Estop, Group, GroupAssembler, Heartbeat, decode_frame,
    encode_enable_frame, encode_estop_clear_frame, encode_estop_frame, encode_group, encode_heartbeat_frame,
)
from hypergoal.drivers.arm import ArmError, SentCommand
from hypergoal.drivers.arm_config import ArmConfig, CanBus, require
from hypergoal.drivers.camera import OpenCVCamera
from hypergoal.drivers.remote import RemoteArm
from hypergoal.drivers.zenoh_session import ZenohCamera, close_quietly, open_session, query
from hypergoal.wire import StateFlag, WireError, ZenohKeys

#: how long a socketcand endpoint probe may take [s]
PROBE_TIMEOUT_S = 0.2
#: closing a socketcand connection waits at most this long for the arm's end to close too, so that the frames
#: written just before reach it instead of being discarded by a reset [s]
CLOSE_LINGER_S = 0.2
_HANGUP = getattr(select, "POLLRDHUP", 0) | select.POLLHUP | select.POLLERR
log = logging.getLogger("hypergoal.can")


def _not_a_partial_read(record: logging.LogRecord) -> bool:
    # python-can warns whenever one TCP read ends inside a frame message; it then waits for the rest, as it should;
    # and it logs a failed read with its traceback, which CanArm reports itself in one line as it reconnects
    message = record.getMessage()
    return not (message.startswith("Got incomplete message") or message.startswith("Failed to receive"))


logging.getLogger("can.interfaces.socketcand.socketcand").addFilter(_not_a_partial_read)


def open_bus(bus: CanBus) -> can.BusABC | None:
    """Open the configured python-can bus; None while a socketcand endpoint refuses connections."""
    if bus.interface != "socketcand":
        try:
            return can.Bus(interface=bus.interface, channel=bus.channel)
        except (can.CanError, OSError, ValueError) as err:
            raise ArmError(f"the CAN bus {bus.interface}/{bus.channel} could not be opened ({err}); check "
                           f"can.interface and can.channel in the arm config and that the interface is up.") from err
    try:
        # python-can's socketcand client retries a refused connection in a busy loop for 10 s: probe first
        socket.create_connection((bus.host, bus.port), timeout=PROBE_TIMEOUT_S).close()
    except OSError:
        return None
    try:
        # tcp_tune sets TCP_NODELAY (without it every frame waits for delayed ACKs: ~40 ms round trips)
        return can.Bus(interface="socketcand", channel=bus.channel, host=bus.host, port=bus.port, tcp_tune=True)
    except (can.CanError, OSError, TimeoutError):
        return None


def bus_socket(bus: can.BusABC | None) -> socket.socket | None:
    """The TCP socket under python-can's socketcand bus (a private attribute of its class), None for other buses or
    a python-can that keeps it elsewhere (then a silent arm counts as a closed connection, as before)."""
    sock = getattr(bus, "_SocketCanDaemonBus__socket", None)
    return sock if isinstance(sock, socket.socket) else None


def peer_closed(sock: socket.socket) -> bool:
    """Whether the other end has closed or reset the TCP connection ``sock`` (poll, nothing is read)."""
    poller = select.poll()
    try:
        poller.register(sock, _HANGUP)
        return bool(poller.poll(0))
    except (OSError, ValueError):  # ValueError: the socket is closed already
        return True


def close_gracefully(sock: socket.socket, linger_s: float = CLOSE_LINGER_S) -> None:
    """Send FIN after everything written, then read until the other end closes too (at most ``linger_s``): a socket
    closed with unread input is reset, which discards what it had written but not yet delivered."""
    try:
        sock.shutdown(socket.SHUT_WR)
        deadline = time.monotonic() + linger_s
        while (left := deadline - time.monotonic()) > 0 and select.select([sock], [], [], left)[0]:
            if not sock.recv(1 << 16):
                break
    except (OSError, ValueError):
        pass


class CanArm(RemoteArm):
    """The Arm interface over CAN (config: ``config/robots/can.yaml``)."""

    state_seq_modulo = 1 << CAN_SEQ_BITS

    def __init__(self, config: ArmConfig, camera_factory: Callable[[Any], Any] | None = None):
        super().__init__(config)
        require(config, "can", "heartbeat_period_s")
        if config.camera.source == "zenoh":
            require(config, "zenoh")
        self.keys = ZenohKeys(config.robot_id)
        self._camera_factory = camera_factory
        self._feedback = GroupAssembler(Group.FEEDBACK, self.robot.n_joints)
        self._bus: can.BusABC | None = None
        self._bus_lock = threading.Lock()
        self._session = None
        self._reader: threading.Thread | None = None
        self._closing = threading.Event()
        self._last_heartbeat_s = -float("inf")
        self._arm_heartbeat_counter: int | None = None
        self._heartbeats_sent = 0
        self.connections = 0          # how often the bus was opened (socketcand: connections made)
        self.commands_not_sent = 0    # commands that could not be written: the connection was down or closed
        self._not_sent_in_outage = 0  # of those, since the link was last up

    def connect(self) -> None:
        if self._reader is not None:
            return
        if self.config.camera.source == "zenoh":
            self._session = open_session(self.config.zenoh)
            self._camera = ZenohCamera(self._session, self.keys.camera_image(self.config.camera.name), self.drops)
        else:
            factory = self._camera_factory or OpenCVCamera
            self._camera = factory(self.config.camera).start()
        self._closing.clear()
        self._reader = threading.Thread(target=self._read_loop, name="can-reader", daemon=True)
        self._reader.start()

    # -- the reader thread ------------------------------------------------------------------------------------------
    def _read_loop(self) -> None:
        period = self.config.heartbeat_period_s
        backoff = self.config.zenoh.retry_init_ms / 1000 if self.config.zenoh else period / 2
        next_heartbeat = 0.0
        while not self._closing.is_set():
            if self._bus is None:
                bus = open_bus(self.config.can)
                if bus is None:
                    self._closing.wait(backoff)
                    continue
                with self._bus_lock:
                    self._bus = bus
                self.connections += 1
                if self.connections > 1:
                    log.warning("CAN link to %s open again (connection %d); %d commands were not sent while it "
                                "was down", self.config.robot_id, self.connections, self._not_sent_in_outage)
                self._not_sent_in_outage = 0
                self._write([encode_heartbeat_frame(False, self._heartbeats_sent), encode_enable_frame(True)])
                self._last_heartbeat_s = time.monotonic()  # the arm gets three periods to answer
            now = time.monotonic()
            if now >= next_heartbeat:
                self._heartbeats_sent += 1
                self._write([encode_heartbeat_frame(False, self._heartbeats_sent)])
                next_heartbeat = now + period
            try:
                message = self._bus.recv(timeout=period / 2)
            except (can.CanError, OSError, ValueError):
                self._drop_bus("its connection failed")
                continue
            if message is not None:
                self._on_message(message)
            elif self._connection_closed(now, period):
                self._drop_bus("the arm's end closed the connection")

    def _connection_closed(self, now: float, period: float) -> bool:
        """Whether the socketcand connection must be opened again: the arm's end closed or reset it. Where the
        socket cannot be looked at, a silent arm (MISSED_HEARTBEATS periods) counts as a closed connection."""
        if self.config.can.interface != "socketcand":
            return False
        sock = bus_socket(self._bus)
        if sock is None:
            return now - self._last_heartbeat_s > MISSED_HEARTBEATS * period
        return peer_closed(sock)

    def _on_message(self, message: can.Message) -> None:
        if message.is_error_frame or message.is_remote_frame:
            self.drops.count("error_frame")
            return
        try:
            decoded = decode_frame(message.arbitration_id, bytes(message.data), extended=message.is_extended_id)
            group = self._feedback.feed(decoded)
        except WireError as err:
            self.drops.count(err.reason)
            return
        if isinstance(decoded, Estop):
            self._estop_seen = True
        elif isinstance(decoded, Heartbeat) and decoded.from_arm:
            self._last_heartbeat_s = time.monotonic()
            self._arm_heartbeat_counter = decoded.counter
        elif group is not None:
            self._on_state(group.joints_rad, group.gripper, group.seq, group.flags, 0)

    def _drop_bus(self, why: str | None = None) -> None:
        """Close the bus (a socketcand connection gracefully: what was written is delivered); the reader opens it
        again unless the arm is closing. ``why`` is logged."""
        with self._bus_lock:
            bus, self._bus = self._bus, None
        if bus is not None:
            if why is not None:
                log.warning("CAN link to %s lost: %s; opening it again", self.config.robot_id, why)
            sock = bus_socket(bus)
            if sock is not None:
                close_gracefully(sock)
            bus.shutdown()
        self._last_heartbeat_s = -float("inf")

    def _write(self, frames: list[tuple[int, bytes]]) -> bool:
        """Send ``frames`` in order; False when the bus is gone or the arm's end has closed the connection (nothing
        written then; the reader opens the bus again)."""
        with self._bus_lock:
            if self._bus is None:
                return False
            sock = bus_socket(self._bus)
            if sock is not None and peer_closed(sock):  # a write would be accepted here and lost there
                return False
            try:
                for can_id, data in frames:
                    self._bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
                return True
            except (can.CanError, OSError):
                return False

    # -- the Arm interface ------------------------------------------------------------------------------------------
    @property
    def link_alive(self) -> bool:
        return time.monotonic() - self._last_heartbeat_s <= MISSED_HEARTBEATS * self.config.heartbeat_period_s

    def _link_conditions(self) -> dict[str, Callable[[], bool]]:
        if self._reader is None:
            raise ArmError("CanArm.connect() must be called before waiting for the arm.")
        return {f"the CAN bus {self.config.can.interface}/{self.config.can.channel}": lambda: self._bus is not None,
                "the arm's heartbeat": lambda: self.link_alive}

    def _hint(self) -> str:
        where = (f"socketcand at {self.config.can.host}:{self.config.can.port}"
                 if self.config.can.interface == "socketcand" else f"{self.config.can.channel}")
        return f"start it (hypergoal-bridge --transport can) or check the bus ({where}) in {self.config.path}"

    def send(self, joint_targets_rad: np.ndarray, gripper: float) -> SentCommand:
        if self._reader is None:
            raise ArmError("CanArm.connect() must be called before sending commands.")
        targets, gripper = self._check_command(joint_targets_rad, gripper)
        written = self._write(encode_group(Group.COMMAND, targets, gripper, self._seq))
        if not written:
            self.commands_not_sent += 1
            self._not_sent_in_outage += 1
            if self._not_sent_in_outage == 1:
                log.warning("CAN link to %s is down: command %d and those after it are not sent until it is open "
                            "again (the arm holds at its command timeout)", self.config.robot_id, self._seq)
        sent = np.rint(targets / JOINT_LSB_RAD) * JOINT_LSB_RAD
        return SentCommand(sent, round(gripper / GRIPPER_LSB) * GRIPPER_LSB, self._seq, written)

    @property
    def host_lost(self) -> bool:
        """Whether the arm's latest state says it lost this host's heartbeat (it holds until ENABLE(1))."""
        return bool(self._arm_flags & StateFlag.HOST_LOST)

    def estop(self) -> None:
        self._estop_seen = True
        self._write([encode_estop_frame()])

    def clear_arm_estop(self) -> None:
        """Clear the arm's e-stop over CAN: ENABLE(0), ESTOP_CLEAR with the newest arm heartbeat counter,
        ENABLE(1) (docs/protocol.md); the arm then holds until a fresh command. ArmError without a live link."""
        counter = self._arm_heartbeat_counter
        if not self.link_alive or counter is None:
            raise ArmError(f"the e-stop can be cleared only while the arm's heartbeat arrives; {self._hint()}.")
        if not self._write([encode_enable_frame(False), encode_estop_clear_frame(counter),
                            encode_enable_frame(True)]):
            raise ArmError(f"the CAN bus went away while clearing the e-stop; {self._hint()}.")
        self.clear_estop()

    def control(self, name: str, message: dict[str, Any] | None = None) -> dict[str, Any]:
        """Query ``ctl/<name>`` over Zenoh (needs camera.source: zenoh); returns the arm's JSON reply."""
        if self._session is None:
            raise ArmError("ctl/* queries need the arm's Zenoh node: connect() first, with camera.source: zenoh.")
        return query(self._session, self.keys.ctl(name), message, self.config.query_timeout_s, self.drops)

    def close(self) -> None:
        if self._reader is None:
            return
        self._closing.set()
        self._reader.join(timeout=2.0)
        self._reader = None
        self._drop_bus()
        if self._camera is not None:
            self._camera.close()
        if self._session is not None:
            close_quietly(self._session.close, "Zenoh session")
            self._session = None
