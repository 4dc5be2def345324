"""The simulated arm's node on the CAN bus: it turns frames into commands for the gate and writes feedback.

Commands from each connection are assembled separately (on a real bus one host sends them); the gripper frame
completes one. Each tick the node writes the feedback group and, every ``heartbeat_period_s``, its heartbeat.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from hypergoal.can_wire import (
    CAN_SEQ_BITS, Enable, Estop, Group, GroupAssembler, Heartbeat, decode_frame, encode_group, encode_heartbeat_frame,
)
from hypergoal.sim_bridge.command_gate import Command, CommandGate
from hypergoal.sim_bridge.socketcand import SocketcandServer
from hypergoal.wire import DropCounter, WireError


class CanNode:
    """Serves the bus at ``host:port`` (socketcand) for an arm of ``n_joints`` joints."""

    def __init__(self, host: str, port: int, channel: str, n_joints: int, gate: CommandGate,
                 heartbeat_period_s: float, drops: DropCounter, log):
        self.n_joints = n_joints
        self.gate = gate
        self.drops = drops
        self._log = log
        self._heartbeat_period_ns = int(heartbeat_period_s * 1e9)
        self._next_heartbeat_ns = 0
        self._heartbeats = 0
        self._assemblers: dict[int, GroupAssembler] = {}
        self._hosts_seen: set[int] = set()
        self._lock = threading.Lock()
        self.server = SocketcandServer(host, port, channel, self._on_frame, drops, on_close=self._on_close)

    def start(self) -> CanNode:
        self.server.start()
        return self

    def _on_frame(self, conn_id: int, can_id: int, data: bytes, extended: bool) -> None:
        arrival_ns = time.monotonic_ns()
        source = f"can:{conn_id}"
        try:
            message = decode_frame(can_id, data, extended=extended)
            with self._lock:
                assembler = self._assemblers.setdefault(conn_id, GroupAssembler(Group.COMMAND, self.n_joints))
            command = assembler.feed(message)
        except WireError as err:
            self.drops.count(err.reason)
            return
        if isinstance(message, Estop):
            self.gate.estop(f"CAN ({source})")
        elif isinstance(message, Enable):
            self.gate.set_enabled(message.enabled, f"CAN ({source})")
        elif isinstance(message, Heartbeat) and not message.from_arm and conn_id not in self._hosts_seen:
            self._hosts_seen.add(conn_id)
            self._log(f"host on {source} is up (protocol version {message.version})")
        elif command is not None:
            self.gate.submit(Command(command.joints_rad, command.gripper, source, command.seq, arrival_ns),
                             seq_bits=CAN_SEQ_BITS)

    def _on_close(self, conn_id: int) -> None:
        with self._lock:
            self._assemblers.pop(conn_id, None)
        if conn_id in self._hosts_seen:
            self._hosts_seen.discard(conn_id)
            self._log(f"host on can:{conn_id} disconnected")

    def publish(self, joints_rad: np.ndarray, gripper: float, seq: int, flags: int, now_ns: int) -> None:
        """Write this tick's feedback group (and the heartbeat when it is due)."""
        frames = encode_group(Group.FEEDBACK, joints_rad, gripper, seq, flags)
        if now_ns >= self._next_heartbeat_ns:
            self._heartbeats += 1
            frames.append(encode_heartbeat_frame(True, self._heartbeats, flags))
            self._next_heartbeat_ns = now_ns + self._heartbeat_period_ns
        self.server.broadcast(frames)

    def close(self) -> None:
        self.server.close()
