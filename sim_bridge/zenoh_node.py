"""The simulated arm's Zenoh node: liveliness, camera, e-stop and ``ctl/*`` always; joint state and commands when
Zenoh is the joint transport.

Queries are queued by Zenoh and answered by the control loop between ticks (:meth:`ZenohNode.answer_queries`), so
the simulator is only ever touched by one thread. The liveliness token is declared last: a client that sees it
finds every subscriber and queryable in place.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from hypergoal.drivers.arm_config import ZenohLink
from hypergoal.drivers.zenoh_session import open_session, source_id
from hypergoal.errors import HypergoalError
from hypergoal.sim_bridge.command_gate import Command, CommandGate
from hypergoal.wire import (
    DropCounter, Kind, WireError, ZenohKeys, decode_control, decode_estop, decode_joints, encode_control,
    encode_image, encode_joints,
)

CONTROL_QUERIES = ("info", "reset", "success", "stats")
QueryHandler = Callable[[str, dict[str, Any], dict[str, str]], dict[str, Any]]


class ZenohNode:
    """Zenoh side of the bridge for robot ``keys.robot_id``, listening on ``link.endpoint``."""

    def __init__(self, link: ZenohLink, keys: ZenohKeys, camera: str, n_joints: int, gate: CommandGate,
                 drops: DropCounter, log, *, joints: bool):
        self.keys, self.n_joints, self.gate, self.drops = keys, n_joints, gate, drops
        self._log = log
        self.source = source_id()
        self._session = session = open_session(link, listen=True)
        data = {"congestion_control": zenoh.CongestionControl.DROP}
        self._camera_pub = session.declare_publisher(keys.camera_image(camera), priority=zenoh.Priority.DATA, **data)
        self._state_pub = (session.declare_publisher(keys.state_joints, priority=zenoh.Priority.DATA_HIGH,
                                                     express=True, **data) if joints else None)
        self._declared: list[Any] = [self._camera_pub] + ([self._state_pub] if joints else [])
        if joints:
            self._declared.append(session.declare_subscriber(keys.cmd_joints, self._on_command))
        self._declared.append(session.declare_subscriber(keys.cmd_estop, self._on_estop))
        self._queryables = {name: session.declare_queryable(keys.ctl(name)) for name in CONTROL_QUERIES}
        self._declared += list(self._queryables.values())
        self._declared.append(session.liveliness().declare_subscriber(f"{keys.prefix}/alive/client/*",
                                                                     self._on_client, history=True))
        self._declared.append(session.liveliness().declare_token(keys.alive_arm))

    # -- Zenoh's threads -----------------------------------------------------------------------------------------------
    def _on_command(self, sample: zenoh.Sample) -> None:
        arrival_ns = time.monotonic_ns()
        try:
            header, joints, gripper = decode_joints(sample.payload.to_bytes(), Kind.JOINT_COMMAND, self.n_joints)
        except WireError as err:
            self.drops.count(err.reason)
            return
        self.gate.submit(Command(joints, gripper, f"zenoh:{header.source:08x}", header.seq, arrival_ns))

    def _on_estop(self, sample: zenoh.Sample) -> None:
        try:
            origin = f"zenoh:{decode_estop(sample.payload.to_bytes()).source:08x}"
        except WireError as err:
            self.drops.count(err.reason)
            origin = "zenoh (malformed payload)"
        self.gate.estop(origin)  # whatever the payload: a message on cmd/estop stops the arm

    def _on_client(self, sample: zenoh.Sample) -> None:
        client = str(sample.key_expr).rsplit("/", 1)[-1]
        self._log(f"client {client} {'is up' if sample.kind == zenoh.SampleKind.PUT else 'went away'}")

    # -- the control loop ----------------------------------------------------------------------------------------------
    def publish(self, joints_rad: np.ndarray, gripper: float, image: np.ndarray, seq: int, flags: int,
                stamp_ns: int) -> None:
        """This tick's joint state (when Zenoh carries joints) and camera frame."""
        if self._state_pub is not None:
            self._state_pub.put(encode_joints(Kind.JOINT_STATE, joints_rad, gripper, source=self.source, seq=seq,
                                              stamp_ns=stamp_ns, flags=flags))
        self._camera_pub.put(encode_image(image, source=self.source, seq=seq, stamp_ns=stamp_ns))

    def answer_queries(self, handler: QueryHandler) -> None:
        """Answer every queued ``ctl/*`` query with ``handler(name, message, parameters)``; a HypergoalError
        becomes an error reply with its sentence."""
        for name, queryable in self._queryables.items():
            while (query := queryable.try_recv()) is not None:
                self._answer(name, query, handler)

    def _answer(self, name: str, query: zenoh.Query, handler: QueryHandler) -> None:
        stamp = {"source": self.source, "seq": 0, "stamp_ns": time.monotonic_ns()}
        try:
            message = decode_control(query.payload.to_bytes())[1] if query.payload is not None else {}
            parameters = {k: v for k, v in query.parameters}
            query.reply(query.key_expr, encode_control(handler(name, message, parameters), **stamp))
        except WireError as err:
            self.drops.count(err.reason)
            query.reply_err(encode_control({"error": f"the query payload is malformed ({err})"}, **stamp))
        except HypergoalError as err:
            query.reply_err(encode_control({"error": str(err)}, **stamp))
        finally:
            query.drop()

    def close(self) -> None:
        for entity in reversed(self._declared):
            entity.undeclare()
        self._session.close()
