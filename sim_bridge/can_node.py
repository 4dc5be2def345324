"""The simulated arm's node on the CAN bus: it turns frames into commands for the gate and writes feedback.

Commands from each connection are assembled separately (on a real bus one host sends them); the gripper frame
completes one. Each tick the node writes the feedback group and, every ``heartbeat_period_s``, its heartbeat.

Host heartbeats: once one has arrived, MISSED_HEARTBEATS periods without any disable the arm (it holds position,
ignores commands and flags HOST_LOST) until a host heartbeat is back and ENABLE(1) arrives. A tick that comes more
than a heartbeat period after the previous one (this process was stalled) does not judge the host: the frames that
arrived meanwhile are read first, and the next tick does. ENABLE(1) and
ESTOP_CLEAR are honoured only while a host heartbeat is live. An e-stop is cleared by the sequence ENABLE(0),
ESTOP_CLEAR carrying the counter of one of the arm's last MISSED_HEARTBEATS heartbeats, ENABLE(1); a refused step
is counted by reason (``estop_clear_*``, ``enable_without_heartbeat``) in the drop counts.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Any

import numpy as np

from hypergoal.can_wire import (
    CAN_SEQ_BITS, MISSED_HEARTBEATS, Enable, Estop, EstopClear, Group, GroupAssembler, Heartbeat, decode_frame,
    encode_group, encode_heartbeat_frame,
)
from hypergoal.sim_bridge.command_gate import Command, CommandGate
from hypergoal.sim_bridge.socketcand import SocketcandServer
from hypergoal.wire import DropCounter, StateFlag, WireError


class CanNode:
    """Serves the bus at ``host:port`` (socketcand, at most ``max_connections`` clients) for an arm of
    ``n_joints`` joints."""

    def __init__(self, host: str, port: int, channel: str, n_joints: int, gate: CommandGate,
                 heartbeat_period_s: float, drops: DropCounter, log, max_connections: int):
        self.n_joints = n_joints
        self.gate = gate
        self.drops = drops
        self._log = log
        self._heartbeat_period_ns = int(heartbeat_period_s * 1e9)
        self._next_heartbeat_ns = 0
        self._heartbeats = 0
        self._recent_heartbeats: collections.deque[int] = collections.deque(maxlen=MISSED_HEARTBEATS)
        self._host_heartbeat_ns: int | None = None   # arrival of the newest host heartbeat while the host is up
        self._host_lost = False
        self.host_heartbeat_losses = 0
        self._last_check_ns: int | None = None   # when _check_host last ran
        self._judged_last_check = True            # a stalled tick skips judging, the next never does
        self.estop_clears = 0
        self._assemblers: dict[int, GroupAssembler] = {}
        self._hosts_seen: set[int] = set()
        self._lock = threading.Lock()
        self.server = SocketcandServer(host, port, channel, self._on_frame, drops, max_connections,
                                       on_close=self._on_close)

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
        elif isinstance(message, Heartbeat) and not message.from_arm:
            self._on_host_heartbeat(conn_id, message, arrival_ns)
        elif isinstance(message, Enable):
            self._on_enable(message.enabled, source, arrival_ns)
        elif isinstance(message, EstopClear):
            self._on_estop_clear(message.counter, source, arrival_ns)
        elif command is not None:
            self.gate.submit(Command(command.joints_rad, command.gripper, source, command.seq, arrival_ns),
                             seq_bits=CAN_SEQ_BITS)

    def _on_host_heartbeat(self, conn_id: int, message: Heartbeat, arrival_ns: int) -> None:
        with self._lock:
            self._host_heartbeat_ns = arrival_ns
            new = conn_id not in self._hosts_seen
            self._hosts_seen.add(conn_id)
        if new:
            self._log(f"host on can:{conn_id} is up (protocol version {message.version})")

    def _host_alive(self, now_ns: int) -> bool:
        with self._lock:
            last = self._host_heartbeat_ns
        return last is not None and now_ns - last <= MISSED_HEARTBEATS * self._heartbeat_period_ns

    def _on_enable(self, enabled: bool, source: str, arrival_ns: int) -> None:
        if enabled and not self._host_alive(arrival_ns):
            self.drops.count("enable_without_heartbeat")
            return
        self.gate.set_enabled(enabled, f"CAN ({source})")
        if enabled:
            self._host_lost = False

    def _on_estop_clear(self, counter: int, source: str, arrival_ns: int) -> None:
        if not self.gate.estopped:
            self.drops.count("estop_clear_not_estopped")
        elif self.gate.enabled:
            self.drops.count("estop_clear_enabled")   # step 1, ENABLE(0), is missing
        elif not self._host_alive(arrival_ns):
            self.drops.count("estop_clear_no_heartbeat")
        elif not self._recent_heartbeat(counter):
            self.drops.count("estop_clear_counter")   # a stale or made-up arm heartbeat counter
        elif self.gate.clear_estop(f"CAN ({source})"):
            self.estop_clears += 1

    def _recent_heartbeat(self, counter: int) -> bool:
        with self._lock:
            return counter in self._recent_heartbeats

    def _on_close(self, conn_id: int) -> None:
        with self._lock:
            self._assemblers.pop(conn_id, None)
            known = conn_id in self._hosts_seen
            self._hosts_seen.discard(conn_id)
        if known:
            self._log(f"host on can:{conn_id} disconnected")

    def _check_host(self, now_ns: int) -> None:
        stalled = self._last_check_ns is not None and now_ns - self._last_check_ns > self._heartbeat_period_ns
        self._last_check_ns = now_ns
        if stalled and self._judged_last_check:  # the arm itself was held up: read what the host sent meanwhile
            self._judged_last_check = False
            return
        self._judged_last_check = True
        with self._lock:
            lost = (self._host_heartbeat_ns is not None
                    and now_ns - self._host_heartbeat_ns > MISSED_HEARTBEATS * self._heartbeat_period_ns)
            if lost:
                self._host_heartbeat_ns = None
        if lost:
            self._host_lost = True
            self.host_heartbeat_losses += 1
            self.gate.set_enabled(False, f"CAN: no host heartbeat for {MISSED_HEARTBEATS} periods")

    def publish(self, joints_rad: np.ndarray, gripper: float, seq: int, flags: int, now_ns: int) -> None:
        """Write this tick's feedback group (and the heartbeat when it is due). The host's heartbeat is checked
        first: HOST_LOST shows from this tick, the hold it causes (HOLDING) from the next."""
        self._check_host(time.monotonic_ns())
        if self._host_lost and self.gate.enabled:   # enabled again, by ENABLE(1) or ctl/reset
            self._host_lost = False
        if self._host_lost:
            flags |= StateFlag.HOST_LOST
        frames = encode_group(Group.FEEDBACK, joints_rad, gripper, seq, flags)
        if now_ns >= self._next_heartbeat_ns:
            self._heartbeats += 1
            with self._lock:
                self._recent_heartbeats.append(self._heartbeats % (1 << 16))
            frames.append(encode_heartbeat_frame(True, self._heartbeats, flags))
            self._next_heartbeat_ns = now_ns + self._heartbeat_period_ns
        self.server.broadcast(frames)

    def stats(self) -> dict[str, Any]:
        """The bus's counts for ctl/stats."""
        return {"connections": self.server.connections, "max_connections": self.server.max_connections,
                "connections_refused": self.server.refused, "host_alive": self._host_alive(time.monotonic_ns()),
                "host_lost": self._host_lost, "host_heartbeat_losses": self.host_heartbeat_losses,
                "estop_clears": self.estop_clears}

    def close(self) -> None:
        self.server.close()
