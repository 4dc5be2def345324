"""Zenoh sessions as the protocol wants them, and the pieces both Zenoh-using arms share.

Peer mode, explicit endpoints, multicast and gossip scouting off: the arm side listens on the configured endpoint
(loopback by default), clients connect to it and never listen themselves, so no traffic leaves that link.
"""

from __future__ import annotations

import json
import secrets
import time
from typing import Any

import zenoh

from hypergoal.drivers.arm import ArmError, CameraFrame
from hypergoal.drivers.arm_config import ZenohLink
from hypergoal.wire import DropCounter, WireError, decode_control, decode_image, encode_control

_logging_ready = False


def source_id() -> int:
    """A random nonzero 32-bit id for the header's ``source`` field (one per sending object)."""
    return secrets.randbits(32) | 1


def session_config(link: ZenohLink, *, listen: bool) -> zenoh.Config:
    """The Zenoh config of the arm side (``listen``) or of a client."""
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps([link.endpoint] if listen else []))
    config.insert_json5("connect/endpoints", json.dumps([] if listen else [link.endpoint]))
    config.insert_json5("connect/retry", json.dumps({"period_init_ms": link.retry_init_ms,
                                                      "period_max_ms": link.retry_max_ms,
                                                      "period_increase_factor": 2}))
    return config


def open_session(link: ZenohLink, *, listen: bool = False) -> zenoh.Session:
    """Open a session; ArmError with the endpoint when Zenoh refuses (a port in use, a malformed endpoint)."""
    global _logging_ready
    if not _logging_ready:
        zenoh.init_log_from_env_or("error")
        _logging_ready = True
    try:
        return zenoh.open(session_config(link, listen=listen))
    except zenoh.ZError as err:
        what = "listen on" if listen else "connect to"
        raise ArmError(f"Zenoh could not {what} {link.endpoint} ({err}); free the port or change zenoh.endpoint "
                       f"in the arm config.") from err


def query(session: zenoh.Session, key: str, message: dict[str, Any] | None, timeout_s: float,
          drops: DropCounter) -> dict[str, Any]:
    """Send a ``ctl/*`` query and return the first valid CONTROL reply; ArmError on an error reply or none."""
    payload = encode_control(message or {}, source=0, seq=0, stamp_ns=time.monotonic_ns())
    for reply in session.get(key, payload=payload, timeout=timeout_s):
        if reply.ok is None:
            try:
                text = decode_control(reply.err.payload.to_bytes())[1].get("error", "")
            except WireError:
                text = "an unreadable error"
            raise ArmError(f"{key} was refused: {text}")
        try:
            return decode_control(reply.ok.payload.to_bytes())[1]
        except WireError as err:
            drops.count(err.reason)
    raise ArmError(f"no reply to {key} within {timeout_s:g} s; check that the arm side is running.")


class ZenohCamera:
    """The newest frame published on ``key`` (decoded in Zenoh's thread, kept as one reference)."""

    def __init__(self, session: zenoh.Session, key: str, drops: DropCounter):
        self.key = key
        self._drops = drops
        self._frame: CameraFrame | None = None
        self._subscriber = session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            header, image = decode_image(sample.payload.to_bytes())
        except WireError as err:
            self._drops.count(err.reason)
            return
        self._frame = CameraFrame(image, time.monotonic_ns(), header.seq, header.stamp_ns)

    def latest(self) -> CameraFrame | None:
        return self._frame

    def close(self) -> None:
        self._subscriber.undeclare()
