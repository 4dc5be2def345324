"""Zenoh sessions as the protocol wants them, and the pieces both Zenoh-using arms share.

Peer mode, explicit endpoints, multicast and gossip scouting off: the arm side listens on the configured endpoint
(loopback by default), clients connect to it and never listen themselves, so no traffic leaves that link.

A ``tls/`` link is mutual TLS (docs/security.md): both sides present a certificate from the CA in the keys folder,
a client accepts only a listener whose certificate may serve (the arm's, for the endpoint's address), and the arm
side's access control (:func:`arm_access_control`, deny by default) lets only the host identity command and reset
it. A plain ``tcp/`` link (``--insecure``) has none of that, and every session opened on one says so in the log.
"""

from __future__ import annotations

import json
import logging
import secrets
import threading
import time
from pathlib import Path
from collections.abc import Callable
from typing import Any

import zenoh

from hypergoal.drivers.arm import ArmError, CameraFrame
from hypergoal.drivers.arm_config import ZenohLink
from hypergoal.drivers.keys import certificate_path, default_keys_dir, private_key_path
from hypergoal.errors import ConfigError
from hypergoal.wire import DropCounter, WireError, decode_control, decode_image, encode_control

_logging_ready = False


def source_id() -> int:
    """A random nonzero 32-bit id for the header's ``source`` field (one per sending object)."""
    return secrets.randbits(32) | 1


#: every message kind Zenoh's access control filters
ACL_MESSAGES = ("put", "delete", "declare_subscriber", "query", "reply", "declare_queryable", "liveliness_token",
                "liveliness_query", "declare_liveliness_subscriber")
#: every key a rule covers: ``**`` does not match chunks that start with ``@`` (ROS 2 liveliness tokens)
ALL_KEYS = ("**", "@ros2_lv/**", "@/*/@ros2_lv/**")
#: the ctl/* queries any peer with a certificate may make (``reset`` and ``lease`` are the host's)
READ_QUERIES = ("info", "success", "stats")
log = logging.getLogger("hypergoal.zenoh")

#: how long closing a session may take before the runtime goes on without it [s]; on a cut link zenoh waits for
#: its link timeouts (~10 s) before it returns
SESSION_CLOSE_TIMEOUT_S = 1.0


def close_quietly(close_call: Callable[[], Any], what: str, timeout_s: float = SESSION_CLOSE_TIMEOUT_S) -> None:
    """Run ``close_call`` (a session's ``close`` or an entity's ``undeclare``) without letting a dead link turn
    shutdown into a traceback or a long wait: a :class:`zenoh.ZError` is logged, and a close still running after
    ``timeout_s`` is left to finish in the background (the process exit ends it)."""

    def close() -> None:
        try:
            close_call()
        except zenoh.ZError as err:
            log.warning(f"closing the {what} failed ({err}); the link is probably down")

    worker = threading.Thread(target=close, name=f"close {what}", daemon=True)
    worker.start()
    worker.join(timeout_s)
    if worker.is_alive():
        log.warning(f"the {what} did not close within {timeout_s:g} s (the link is probably down); going on without it")


def arm_access_control(host: str) -> dict[str, Any]:
    """The arm side's access control: deny by default; any peer with a certificate from the CA may subscribe,
    declare and query liveliness, query ``ctl/info``/``success``/``stats`` and publish ``cmd/estop``; only the
    certificate common name ``host`` may publish anything else (``cmd/joints``, ROS 2 commands) and query
    ``ctl/reset`` and ``ctl/lease``. The arm's own messages go out to every peer."""
    def rule(rule_id: str, flow: str, messages, keys) -> dict[str, Any]:
        return {"id": rule_id, "permission": "allow", "flows": [flow], "messages": list(messages),
                "key_exprs": list(keys)}

    rules = [rule("arm_out", "egress", ACL_MESSAGES, ALL_KEYS),
             rule("observe", "ingress", ("declare_subscriber", "declare_liveliness_subscriber", "liveliness_token",
                                         "liveliness_query", "reply"), ALL_KEYS),
             rule("read", "ingress", ("query",), [f"hypergoal/*/ctl/{name}" for name in READ_QUERIES]),
             rule("estop", "ingress", ("put",), ["hypergoal/*/cmd/estop"]),
             rule("command", "ingress", ACL_MESSAGES, ALL_KEYS)]
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": [{"id": "peer"}, {"id": "host", "cert_common_names": [host]}],
            "policies": [{"rules": ["arm_out", "observe", "read", "estop"], "subjects": ["peer"]},
                         {"rules": ["command"], "subjects": ["host"]}]}


def keys_folder(link: ZenohLink) -> Path:
    """The folder of the link's certificates (its ``tls.keys``, else :func:`default_keys_dir`)."""
    return Path(link.tls.keys) if link.tls.keys is not None else default_keys_dir()


def tls_files(link: ZenohLink, identity: str) -> dict[str, Path]:
    """The CA certificate and ``identity``'s certificate and key; ConfigError naming the command that makes a
    missing one."""
    folder = keys_folder(link)
    files = {"ca": certificate_path(folder, "ca"), "certificate": certificate_path(folder, identity),
             "private_key": private_key_path(folder, identity)}
    for what, path in files.items():
        if not path.is_file():
            make = f"hypergoal-keys init {folder}" if what == "ca" or identity in (link.tls.arm, link.tls.host) \
                else f"hypergoal-keys issue {identity} {folder}"
            raise ConfigError(f"the Zenoh link's {what.replace('_', ' ')} {path} does not exist; run {make} (or set "
                              f"zenoh.tls.keys or $HYPERGOAL_KEYS to the folder that holds it).")
    return files


def session_config(link: ZenohLink, *, listen: bool, identity: str | None = None) -> zenoh.Config:
    """The Zenoh config of the arm side (``listen``) or of a client; on a TLS link the side presents
    ``identity`` (default: the arm's when listening, else the host's)."""
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps([link.endpoint] if listen else []))
    config.insert_json5("connect/endpoints", json.dumps([] if listen else [link.endpoint]))
    config.insert_json5("connect/retry", json.dumps({"period_init_ms": link.retry_init_ms,
                                                      "period_max_ms": link.retry_max_ms,
                                                      "period_increase_factor": 2}))
    if link.tls is None:
        return config
    files = tls_files(link, identity or (link.tls.arm if listen else link.tls.host))
    side = "listen" if listen else "connect"
    config.insert_json5("transport/link/tls", json.dumps({
        "root_ca_certificate": str(files["ca"]), f"{side}_certificate": str(files["certificate"]),
        f"{side}_private_key": str(files["private_key"]), "enable_mtls": True, "verify_name_on_connect": True}))
    if listen:
        config.insert_json5("access_control", json.dumps(arm_access_control(link.tls.host)))
    return config


def open_session(link: ZenohLink, *, listen: bool = False, identity: str | None = None) -> zenoh.Session:
    """Open a session (``identity``: see :func:`session_config`); ConfigError for a missing certificate, ArmError
    with the endpoint when Zenoh refuses (a port in use, a malformed endpoint, an unreadable certificate)."""
    global _logging_ready
    if not _logging_ready:
        zenoh.init_log_from_env_or("error")
        _logging_ready = True
    config = session_config(link, listen=listen, identity=identity)
    if link.tls is None:
        log.warning(f"the Zenoh link {link.endpoint} is plain TCP (--insecure): no authentication, no access "
                    f"control; anyone who reaches it can command the arm and clear its e-stop")
    try:
        return zenoh.open(config)
    except zenoh.ZError as err:
        what = "listen on" if listen else "connect to"
        raise ArmError(f"Zenoh could not {what} {link.endpoint} ({err}); free the port or change zenoh.endpoint "
                       f"in the arm config.") from err


def query(session: zenoh.Session, key: str, message: dict[str, Any] | None, timeout_s: float,
          drops: DropCounter, source: int = 0) -> dict[str, Any]:
    """Send a ``ctl/*`` query (``source``: the header's, the sender's command source) and return the first valid
    CONTROL reply; ArmError on an error reply or none."""
    payload = encode_control(message or {}, source=source, seq=0, stamp_ns=time.monotonic_ns())
    for reply in session.get(key, payload=payload, timeout=timeout_s):
        if reply.ok is None:
            raw = reply.err.payload.to_bytes()
            try:
                text = decode_control(raw)[1].get("error", "")
            except WireError:  # not the arm's reply but Zenoh's own, e.g. its query timeout
                said = raw[:200].decode("utf-8", "replace").strip()
                if "timeout" in said.lower():
                    break
                text = f"Zenoh answered {said!r}" if said else "an empty error reply"
            raise ArmError(f"{key} was refused: {text}")
        try:
            return decode_control(reply.ok.payload.to_bytes())[1]
        except WireError as err:
            drops.count(err.reason)
    raise ArmError(f"no reply to {key} within {timeout_s:g} s; check that the arm side is running, and that this "
                   f"side's certificate may ask it (docs/security.md).")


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
        close_quietly(self._subscriber.undeclare, "camera subscriber")
