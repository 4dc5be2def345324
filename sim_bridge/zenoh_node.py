"""The simulated arm's Zenoh node: liveliness, camera, e-stop and ``ctl/*`` always; joint state and commands when
Zenoh is the joint transport; with ``ros2``, also the ROS 2 topics of ``docs/ros2.md`` (joint state and camera out,
joint commands in).

Every command, native or ROS 2, enters the command gate through :meth:`ZenohNode._submit`, which drops (and counts)
any with the wrong number of joints or a non-finite value; the simulator clips what it applies to its joint ranges.

Native and ROS 2 commands pass the command lease first (:class:`~hypergoal.sim_bridge.command_lease.CommandLease`:
one commander at a time, granted by ``ctl/lease`` and ended when its holder's liveliness token goes away); while a
host holds it, only that host may ``ctl/reset``.

Queries are queued by Zenoh and answered by the control loop between ticks (:meth:`ZenohNode.answer_queries`), so
the simulator is only ever touched by one thread. The liveliness token is declared last: a client that sees it
finds every subscriber and queryable in place.
"""

from __future__ import annotations

import itertools
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from hypergoal import ros2
from hypergoal.drivers.arm_config import ZenohLink
from hypergoal.drivers.zenoh_ros2 import ArmStatePublisher, Ros2Node
from hypergoal.drivers.zenoh_session import open_session, source_id
from hypergoal.errors import HypergoalError
from hypergoal.robot import RobotDescription
from hypergoal.sim_bridge.command_gate import Command, CommandGate
from hypergoal.sim_bridge.command_lease import CommandLease, LeaseRefused
from hypergoal.wire import (
    DropCounter, Kind, WireError, ZenohKeys, decode_control, decode_estop, decode_joints, encode_control,
    encode_image, encode_joints,
)

CONTROL_QUERIES = ("info", "reset", "success", "stats", "lease")
ROS2_NODE_NAME = "hypergoal_arm"
#: while a host holds the command lease, the arm checks this often that its session is still connected [s]
PEERS_CHECK_PERIOD_S = 0.2
QueryHandler = Callable[[str, dict[str, Any], dict[str, str]], dict[str, Any]]


class ZenohNode:
    """Zenoh side of the bridge for ``robot`` ``keys.robot_id``, listening on ``link.endpoint``; with ``ros2``,
    also a ROS 2 node on those topics."""

    def __init__(self, link: ZenohLink, keys: ZenohKeys, camera: str, robot: RobotDescription, gate: CommandGate,
                 drops: DropCounter, log, *, joints: bool, ros2_topics: ros2.Ros2Topics | None = None):
        self.keys, self.robot, self.n_joints, self.gate, self.drops = keys, robot, robot.n_joints, gate, drops
        self._log = log
        self.source = source_id()
        self.lease = CommandLease(keys.robot_id, gate.command_timeout_ns / 1e9)
        self._peers_checked_s = 0.0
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
        self._ros2_node = self._ros2_state = None
        if ros2_topics is not None:
            self._ros2_node = Ros2Node(session, ros2_topics, ROS2_NODE_NAME)
            self._ros2_state = ArmStatePublisher(self._ros2_node, robot)
            self._ros2_seq: defaultdict[str, itertools.count] = defaultdict(lambda: itertools.count(1))
            for topic, type_name in ((ros2_topics.joint_command, ros2.FLOAT64_MULTI_ARRAY),
                                     (ros2_topics.joint_trajectory, ros2.JOINT_TRAJECTORY)):
                self._ros2_node.subscribe(topic, type_name, self._ros2_command_handler(type_name))
        self._declared.append(session.liveliness().declare_token(keys.alive_arm))

    # -- Zenoh's threads -----------------------------------------------------------------------------------------------
    def _on_command(self, sample: zenoh.Sample) -> None:
        arrival_ns = time.monotonic_ns()
        try:
            header, joints, gripper = decode_joints(sample.payload.to_bytes(), Kind.JOINT_COMMAND, self.n_joints)
        except WireError as err:
            self.drops.count(err.reason)
            return
        self._submit(joints, gripper, f"zenoh:{header.source:08x}", header.seq, arrival_ns)

    def _ros2_command_handler(self, type_name: str) -> Callable[[bytes, bytes | None, str], None]:
        def on_command(payload: bytes, attachment: bytes | None, key: str) -> None:
            arrival_ns = time.monotonic_ns()
            try:
                joints, gripper_width_m = ros2.decode_joint_command(type_name, payload, self.robot.joint_names)
                if attachment is None:  # through zenoh-bridge-ros2dds: no sequence numbers, count arrivals
                    source, seq = f"ros2:{key}", next(self._ros2_seq[key])
                else:  # rmw_zenoh: the publisher's GID and sequence number
                    seq, _, gid = ros2.decode_attachment(attachment)
                    source = f"ros2:{gid.hex()}"
            except WireError as err:
                self.drops.count(err.reason)
                return
            self._submit(joints, ros2.width_to_fraction(gripper_width_m, self.robot.gripper_width_max_m), source,
                         seq, arrival_ns)

        return on_command

    def _submit(self, joints_rad: np.ndarray, gripper: float, source: str, seq: int, arrival_ns: int) -> None:
        """The one way into the gate: ``n_joints`` finite targets [rad] and a finite gripper fraction, or the
        command is counted (``length``, ``non_finite``) and dropped."""
        if joints_rad.shape != (self.n_joints,):
            self.drops.count("length")
        elif not (np.all(np.isfinite(joints_rad)) and np.isfinite(gripper)):
            self.drops.count("non_finite")
        elif self.lease.admits(source, arrival_ns):
            self.gate.submit(Command(joints_rad, gripper, source, seq, arrival_ns))

    def _on_estop(self, sample: zenoh.Sample) -> None:
        try:
            origin = f"zenoh:{decode_estop(sample.payload.to_bytes()).source:08x}"
        except WireError as err:
            self.drops.count(err.reason)
            origin = "zenoh (malformed payload)"
        self.gate.estop(origin)  # whatever the payload: a message on cmd/estop stops the arm

    def _on_client(self, sample: zenoh.Sample) -> None:
        client = str(sample.key_expr).rsplit("/", 1)[-1]
        self.lease.client_alive(client, sample.kind == zenoh.SampleKind.PUT)
        self._log(f"client {client} {'is up' if sample.kind == zenoh.SampleKind.PUT else 'went away'}")

    # -- the control loop ----------------------------------------------------------------------------------------------
    def publish(self, joints_rad: np.ndarray, gripper: float, image: np.ndarray, seq: int, flags: int,
                stamp_ns: int) -> None:
        """This tick's joint state (when Zenoh carries joints) and camera frame, and both over ROS 2 when on."""
        if self._state_pub is not None:
            self._state_pub.put(encode_joints(Kind.JOINT_STATE, joints_rad, gripper, source=self.source, seq=seq,
                                              stamp_ns=stamp_ns, flags=flags))
        self._camera_pub.put(encode_image(image, source=self.source, seq=seq, stamp_ns=stamp_ns))
        if self._ros2_state is not None:
            self._ros2_state.publish_state(joints_rad, gripper, seq)
            self._ros2_state.publish_image(image, seq)

    def answer_queries(self, handler: QueryHandler) -> None:
        """Answer every queued ``ctl/*`` query with ``handler(name, message, parameters)``; a HypergoalError
        becomes an error reply with its sentence."""
        now_s = time.monotonic()
        if self.lease.holder is not None and now_s - self._peers_checked_s >= PEERS_CHECK_PERIOD_S:
            self.lease.connected({str(zid) for zid in self._session.info.peers_zid()})
            self._peers_checked_s = now_s
        for name, queryable in self._queryables.items():
            while (query := queryable.try_recv()) is not None:
                self._answer(name, query, handler)

    def _answer(self, name: str, query: zenoh.Query, handler: QueryHandler) -> None:
        stamp = {"source": self.source, "seq": 0, "stamp_ns": time.monotonic_ns()}
        try:
            header, message = decode_control(query.payload.to_bytes()) if query.payload is not None else (None, {})
            source = f"zenoh:{header.source:08x}" if header is not None else "zenoh:none"
            if name == "lease":
                reply = self.lease.request(message.get("session"), source)
            elif name == "reset" and not self.lease.admits_control(source):
                raise LeaseRefused(f"ctl/reset is only for the host that holds the command lease of arm "
                                   f"{self.keys.robot_id!r}; stop that host's hypergoal-run first.")
            else:
                reply = handler(name, message, {k: v for k, v in query.parameters})
            query.reply(query.key_expr, encode_control(reply, **stamp))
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
        if self._ros2_node is not None:
            self._ros2_node.close()
        self._session.close()
