"""A ROS 2 node on an open Zenoh session, as rmw_zenoh and zenoh-bridge-ros2dds see it (``docs/ros2.md``).

Each topic is served on both key forms: rmw_zenoh's (``<domain>/<topic>/<DDS type>/<RIHS01 hash>``, every sample
with rmw_zenoh's attachment) and zenoh-bridge-ros2dds's (``<topic>``, plain CDR). Zenoh sends nothing on a key
nobody subscribes to, so the unused form costs one ``put`` call. Liveliness tokens of both kinds make the node, its
publishers and its subscriptions show up in ``ros2 node list`` / ``ros2 topic list``.

:func:`open_ros2_session` opens a session the way an rmw_zenoh node does, for a process whose own Zenoh link (the
runtime's, which only connects to the arm) is not where the ROS 2 graph is.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from hypergoal import ros2
from hypergoal.errors import ConfigError
from hypergoal.robot import RobotDescription

#: called with (CDR payload, rmw_zenoh attachment or None, the key it came on)
Ros2Callback = Callable[[bytes, bytes | None, str], None]
#: where an rmw_zenoh node looks for the Zenoh router when ZENOH_SESSION_CONFIG_URI is not set
RMW_ZENOH_ROUTER = "tcp/localhost:7447"


def open_ros2_session() -> zenoh.Session:
    """A session configured as an rmw_zenoh node's: the file ``ZENOH_SESSION_CONFIG_URI`` names, else peer mode
    connecting to the router at :data:`RMW_ZENOH_ROUTER` (retried while it is absent), no multicast scouting."""
    path = os.environ.get("ZENOH_SESSION_CONFIG_URI")
    try:
        if path:
            config = zenoh.Config.from_file(path)
        else:
            config = zenoh.Config()
            config.insert_json5("mode", '"peer"')
            config.insert_json5("scouting/multicast/enabled", "false")
            config.insert_json5("listen/endpoints", json.dumps(["tcp/localhost:0"]))
            config.insert_json5("connect/endpoints", json.dumps([RMW_ZENOH_ROUTER]))
        return zenoh.open(config)
    except zenoh.ZError as err:
        where = f"the Zenoh config {path} (ZENOH_SESSION_CONFIG_URI)" if path else RMW_ZENOH_ROUTER
        raise ConfigError(f"could not open the ROS 2 Zenoh session from {where} ({err}); fix the file or unset "
                          f"ZENOH_SESSION_CONFIG_URI.") from err


class Ros2Node:
    """The node ``name`` in ``topics.namespace`` on ``topics.domain_id``, on ``session`` (owned by the caller)."""

    def __init__(self, session: zenoh.Session, topics: ros2.Ros2Topics, name: str):
        self._session, self.topics, self.name = session, topics, name
        self.zid = str(session.zid())
        self._entities = 0
        self._declared: list[Any] = [session.liveliness().declare_token(
            ros2.rmw_node_token(topics.domain_id, self.zid, 0, topics.namespace, name))]

    def _tokens(self, kind: str, topic: str, type_name: str) -> str:
        self._entities += 1
        token = ros2.rmw_endpoint_token(self.topics.domain_id, self.zid, 0, self._entities, kind,
                                        self.topics.namespace, self.name, topic, type_name)
        self._declared += [self._session.liveliness().declare_token(token),
                           self._session.liveliness().declare_token(
                               ros2.bridge_endpoint_token(self.zid, kind, topic, type_name))]
        return token

    def publisher(self, topic: str, type_name: str, **options: Any) -> Ros2Publisher:
        """A publisher of ``type_name`` on ``topic``; ``options`` go to both Zenoh publishers."""
        gid = ros2.entity_gid(self._tokens("MP", topic, type_name))
        publishers = [self._session.declare_publisher(key, **options) for key in
                      (ros2.rmw_topic_key(self.topics.domain_id, topic, type_name), ros2.bridge_topic_key(topic))]
        self._declared += publishers
        return Ros2Publisher(*publishers, gid)

    def subscribe(self, topic: str, type_name: str, callback: Ros2Callback) -> None:
        """Call ``callback`` (in Zenoh's thread) for each sample of ``type_name`` on ``topic``, either key form."""
        self._tokens("MS", topic, type_name)

        def on_sample(sample: zenoh.Sample) -> None:
            attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
            callback(sample.payload.to_bytes(), attachment, str(sample.key_expr))

        for key in (ros2.rmw_topic_key(self.topics.domain_id, topic, type_name), ros2.bridge_topic_key(topic)):
            self._declared.append(self._session.declare_subscriber(key, on_sample,
                                                                   allowed_origin=zenoh.Locality.REMOTE))

    def close(self) -> None:
        for entity in reversed(self._declared):
            entity.undeclare()
        self._declared = []


class Ros2Publisher:
    """One topic's two Zenoh publishers; :meth:`put` sends a CDR payload on both."""

    def __init__(self, rmw: zenoh.Publisher, bridge: zenoh.Publisher, gid: bytes):
        self._rmw, self._bridge, self.gid = rmw, bridge, gid

    def put(self, payload: bytes, seq: int) -> None:
        """``seq``: the attachment's sequence number (+1 per sample from 1, as rmw_zenoh counts)."""
        self._rmw.put(payload, attachment=ros2.encode_attachment(seq, time.time_ns(), self.gid))
        self._bridge.put(payload)


class ArmStatePublisher:
    """``joint_states`` (JointState) and the camera (Image) of one arm on a :class:`Ros2Node`."""

    def __init__(self, node: Ros2Node, robot: RobotDescription):
        data = {"congestion_control": zenoh.CongestionControl.DROP}
        self._robot = robot
        self._camera_frame = f"{node.topics.camera}_optical_frame"
        self._state = node.publisher(node.topics.joint_states, ros2.JOINT_STATE, priority=zenoh.Priority.DATA_HIGH,
                                     express=True, **data)
        self._image = node.publisher(node.topics.image, ros2.IMAGE, priority=zenoh.Priority.DATA, **data)

    def publish_state(self, joints_rad: np.ndarray, gripper: float, seq: int) -> None:
        """Joints (J,) [rad] and the gripper opening fraction [0, 1] (sent as a width [m])."""
        self._state.put(ros2.encode_joint_state(self._robot.joint_names, joints_rad,
                                                gripper * self._robot.gripper_width_max_m, time.time_ns()), seq)

    def publish_image(self, image: np.ndarray, seq: int) -> None:
        """An (H, W, C) uint8 frame."""
        self._image.put(ros2.encode_image(image, time.time_ns(), self._camera_frame), seq)

