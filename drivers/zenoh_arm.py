"""ZenohArm: an arm that speaks docs/protocol.md over Zenoh (the bridge's simulated arm, or a real arm's node).

Subscribes ``state/joints``, ``camera/<name>/image`` and ``cmd/estop``; publishes ``cmd/joints`` and ``cmd/estop``;
watches the arm's liveliness token. ``wait_ready`` returns only when the token is up, both publishers match the
arm's subscribers (Zenoh drops what is published before a route exists, so a command sent after that is not lost),
a state and a frame have arrived, ``ctl/info`` names the joints of this arm's robot description, and the arm
granted this session the command lease (``ctl/lease``: one commander at a time; docs/security.md). Over a ``tls/``
link the session presents the host's certificate (or ``identity``'s) and accepts only an arm presenting the arm's.

With :func:`republish_ros2` (``hypergoal-run --ros2``) it also publishes the arm's joint state and camera frames on
the ROS 2 topics of ``docs/ros2.md``, for an arm whose own node does not (its ``ctl/info`` has no ``ros2``), on a
second Zenoh session opened as an rmw_zenoh node opens its own (the link to the arm stays as it is).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from hypergoal.drivers.arm import ArmError, SentCommand
from hypergoal.drivers.arm_config import ArmConfig, require
from hypergoal.drivers.remote import RemoteArm
from hypergoal.drivers.zenoh_ros2 import ArmStatePublisher, Ros2Node, open_ros2_session
from hypergoal.drivers.zenoh_session import (
    ZenohCamera,
    close_quietly,
    keys_folder,
    open_session,
    query,
    source_id,
)
from hypergoal.errors import UsageError
from hypergoal.ros2 import Ros2Topics
from hypergoal.wire import (
    Kind, WireError, ZenohKeys, decode_estop, decode_image, decode_joints, encode_estop, encode_joints,
)

ROS2_NODE_NAME = "hypergoal_run"
#: while the arm has not yet seen this session's liveliness token, ctl/lease is asked again this often [s]
LEASE_RETRY_S = 0.02


class ZenohArm(RemoteArm):
    """The Arm interface over Zenoh (config: ``config/robots/zenoh.yaml``)."""

    def __init__(self, config: ArmConfig):
        super().__init__(config)
        require(config, "zenoh")
        self.keys = ZenohKeys(config.robot_id)
        self.source = source_id()
        self.identity: str | None = None  # the certificate presented over TLS (None: the config's host)
        self.take_lease = True  # wait_ready takes the command lease (False: an observer that never commands)
        self.lease: dict[str, Any] | None = None  # the arm's ctl/lease reply once granted
        self._session: zenoh.Session | None = None
        self._declared: list[Any] = []
        self._cmd_pub: zenoh.Publisher | None = None
        self._estop_pub: zenoh.Publisher | None = None
        self._arm_alive = False
        self._estop_seq = 0
        self.info: dict[str, Any] | None = None
        self.ros2_topics: Ros2Topics | None = None
        self._ros2_session: zenoh.Session | None = None
        self._ros2_node: Ros2Node | None = None
        self._ros2_state: ArmStatePublisher | None = None

    def connect(self) -> None:
        if self._session is not None:
            return
        self._session = session = open_session(self.config.zenoh, identity=self.identity)
        # remote destinations only: this session's own cmd/estop subscriber must not count as a route to the arm
        realtime = {"congestion_control": zenoh.CongestionControl.BLOCK, "priority": zenoh.Priority.REAL_TIME,
                    "express": True, "allowed_destination": zenoh.Locality.REMOTE}
        self._cmd_pub = session.declare_publisher(self.keys.cmd_joints, **realtime)
        self._estop_pub = session.declare_publisher(self.keys.cmd_estop, **realtime)
        self._declared = [
            self._cmd_pub, self._estop_pub,
            session.declare_subscriber(self.keys.state_joints, self._on_state_sample),
            session.declare_subscriber(self.keys.cmd_estop, self._on_estop_sample,
                                       allowed_origin=zenoh.Locality.REMOTE),
            session.liveliness().declare_subscriber(self.keys.alive_arm, self._on_alive, history=True),
            session.liveliness().declare_token(self.keys.alive_client(str(session.zid()))),
        ]
        self._camera = ZenohCamera(session, self.keys.camera_image(self.config.camera.name), self.drops)

    # -- receive (Zenoh's threads) ----------------------------------------------------------------------------------
    def _on_state_sample(self, sample: zenoh.Sample) -> None:
        try:
            header, joints, gripper = decode_joints(sample.payload.to_bytes(), Kind.JOINT_STATE, self.robot.n_joints)
        except WireError as err:
            self.drops.count(err.reason)
            return
        self._on_state(joints, gripper, header.seq, header.flags, header.stamp_ns)
        if self._ros2_state is not None:
            self._ros2_state.publish_state(joints, gripper, header.seq)

    def _on_camera_for_ros2(self, sample: zenoh.Sample) -> None:
        try:
            header, image = decode_image(sample.payload.to_bytes())
        except WireError:
            return  # counted by the camera's own subscriber
        if self._ros2_state is not None:
            self._ros2_state.publish_image(image, header.seq)

    def _on_estop_sample(self, sample: zenoh.Sample) -> None:
        try:
            decode_estop(sample.payload.to_bytes())
        except WireError as err:
            self.drops.count(err.reason)
        self._estop_seen = True  # an e-stop key carrying garbage is still an e-stop

    def _on_alive(self, sample: zenoh.Sample) -> None:
        self._arm_alive = sample.kind == zenoh.SampleKind.PUT

    @property
    def link_alive(self) -> bool:
        return self._arm_alive

    # -- readiness --------------------------------------------------------------------------------------------------
    def _link_conditions(self) -> dict[str, Callable[[], bool]]:
        if self._session is None:
            raise ArmError("ZenohArm.connect() must be called before waiting for the arm.")
        return {f"liveliness token {self.keys.alive_arm}": lambda: self._arm_alive,
                f"a route for {self.keys.cmd_joints}": lambda: self._cmd_pub.matching_status.matching,
                f"a route for {self.keys.cmd_estop}": lambda: self._estop_pub.matching_status.matching}

    def _hint(self) -> str:
        link = self.config.zenoh
        trust = "" if link.tls is None else (f", and that whatever listens there presents the arm's certificate "
                                             f"{link.tls.arm}.pem from the CA in {keys_folder(link)}")
        return (f"start it (hypergoal-bridge --transport zenoh) or check zenoh.endpoint {link.endpoint} in "
                f"{self.config.path}{trust}")

    def wait_ready(self, timeout_s: float | None = None) -> None:
        timeout_s = self.config.ready_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        super().wait_ready(timeout_s)
        self.info = self.control("info")
        names = tuple(self.info.get("joint_names", ()))
        if names != self.robot.joint_names:
            raise ArmError(f"arm {self.config.robot_id!r} reports the joints {list(names)}, but the robot description "
                           f"{self.robot.name} has {list(self.robot.joint_names)}; point the arm config's description "
                           f"at the right robot.")
        if self.take_lease:
            self._take_lease(deadline)
        if self.ros2_topics is not None and self._ros2_node is None and not self.info.get("ros2"):
            self._ros2_session = open_ros2_session()
            self._ros2_node = Ros2Node(self._ros2_session, self.ros2_topics, ROS2_NODE_NAME)
            self._ros2_state = ArmStatePublisher(self._ros2_node, self.robot)
            self._declared.append(self._session.declare_subscriber(self.keys.camera_image(self.config.camera.name),
                                                                   self._on_camera_for_ros2))

    def _take_lease(self, deadline: float) -> None:
        """Ask ``ctl/lease`` until granted; ArmError (the arm's sentence) while another host holds it."""
        session = str(self._session.zid())
        while not (reply := self.control("lease", {"session": session})).get("granted"):
            if time.monotonic() >= deadline:
                raise ArmError(f"arm {self.config.robot_id!r} did not see this host's liveliness token "
                               f"{self.keys.alive_client(session)} in time for the command lease; check the link.")
            time.sleep(LEASE_RETRY_S)
        self.lease = reply

    @property
    def ros2_republishing(self) -> bool:
        """Whether this side publishes the arm's ROS 2 topics (asked for, and the arm does not)."""
        return self._ros2_state is not None

    # -- commands ---------------------------------------------------------------------------------------------------
    def send(self, joint_targets_rad: np.ndarray, gripper: float) -> SentCommand:
        targets, gripper = self._check_command(joint_targets_rad, gripper)
        payload = encode_joints(Kind.JOINT_COMMAND, targets, gripper, source=self.source, seq=self._seq,
                                stamp_ns=time.monotonic_ns())
        if self._cmd_pub is None:
            raise ArmError("ZenohArm.connect() must be called before sending commands.")
        self._cmd_pub.put(payload)
        sent = targets.astype(np.float32).astype(np.float64)
        return SentCommand(sent, float(np.float32(gripper)), self._seq)

    def estop(self) -> None:
        self._estop_seen = True
        if self._estop_pub is not None:
            self._estop_seq += 1
            self._estop_pub.put(encode_estop(source=self.source, seq=self._estop_seq, stamp_ns=time.monotonic_ns()))

    # -- ctl/* ------------------------------------------------------------------------------------------------------
    def control(self, name: str, message: dict[str, Any] | None = None) -> dict[str, Any]:
        """Query ``ctl/<name>`` (info, reset, success, stats) and return the arm's JSON reply."""
        if self._session is None:
            raise ArmError("ZenohArm.connect() must be called before querying the arm.")
        return query(self._session, self.keys.ctl(name), message, self.config.query_timeout_s, self.drops,
                     source=self.source)

    def close(self) -> None:
        if self._session is None:
            return
        if self._camera is not None:
            self._camera.close()
        self._ros2_state = None
        for entity in reversed(self._declared):
            close_quietly(entity.undeclare, "Zenoh declaration")
        self._declared = []
        if self._ros2_node is not None:
            self._ros2_node.close()
            close_quietly(self._ros2_session.close, "ROS 2 Zenoh session")
            self._ros2_node = self._ros2_session = None
        close_quietly(self._session.close, "Zenoh session")
        self._session = self._cmd_pub = self._estop_pub = self.lease = None
        self._arm_alive = False


def republish_ros2(arm: Any, namespace: str) -> None:
    """Make ``arm`` (a ZenohArm, before ``connect()``) publish its joint state and camera over ROS 2 under
    ``namespace`` (empty: ``/<robot id>``) on ``ROS_DOMAIN_ID``, unless the arm itself does; UsageError for another
    kind of arm, ConfigError for a name ROS 2 does not take."""
    if not isinstance(arm, ZenohArm):
        raise UsageError("--ros2 publishes what a Zenoh arm sends; use it with --robot zenoh (or run the arm's own "
                         "node with ROS 2 on).")
    arm.ros2_topics = Ros2Topics.for_arm(namespace or arm.config.robot_id, arm.config.camera.name)
