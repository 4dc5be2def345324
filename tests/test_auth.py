"""The Zenoh link's authentication, access control and command lease (docs/security.md), attacked over real
processes: the bridge, hypergoal-run, hypergoal-estop and hand-written zenoh-python peers, each its own process on
loopback. Every attack is judged by the joint positions the arm measures and by its own counts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from hypergoal.drivers.arm import ArmError
from hypergoal.drivers.arm_config import load_arm_config
from hypergoal.drivers.registry import open_arm
from hypergoal.drivers.zenoh_session import open_session
from hypergoal.errors import ConfigError
from hypergoal.robot import load_robot
from hypergoal.wire import Kind, encode_joints
from tests.bridge_fixtures import WAIT_S, BridgeProcess, free_port, wait_for, write_arm_config

ROOT = Path(__file__).resolve().parents[1]
GOAL = ROOT / "examples" / "pick_place" / "goal.png"
HOME = np.asarray(load_robot("panda").home_rad)
RAISED = HOME + np.array([1.0, 0, 0, 0, 0, 0, 0])  # joint 1 turned by 1 rad: what every attacker asks for
RUN = [sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(GOAL), "--json"]

#: a peer with no certificate of its own: plain TCP, or TLS trusting the CA (public) but presenting nothing. It asks
#: for joint 1 at 1 rad for 1.5 s, then ctl/reset (what would clear an e-stop), and says what its session saw.
STRANGER = r"""
import json, sys, time, zenoh
from hypergoal.wire import Kind, encode_control, encode_joints
endpoint, ca, robot_id, target = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
c = zenoh.Config()
c.insert_json5("mode", '"peer"')
c.insert_json5("scouting/multicast/enabled", "false")
c.insert_json5("connect/endpoints", json.dumps([endpoint]))
if endpoint.startswith("tls/"):
    c.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(ca))
s = zenoh.open(c)
pub = s.declare_publisher(f"hypergoal/{robot_id}/cmd/joints")
for seq in range(1, 76):
    pub.put(encode_joints(Kind.JOINT_COMMAND, target, 1.0, source=0x5EED, seq=seq, stamp_ns=time.monotonic_ns()))
    time.sleep(0.02)
replies = list(s.get(f"hypergoal/{robot_id}/ctl/reset", payload=encode_control({}, source=0x5EED, seq=0,
                                                                                stamp_ns=0), timeout=1.0))
print(json.dumps({"peers": len(list(s.info.peers_zid())), "reset_replies": len(replies)}))
s.close()
"""

#: an arm impostor listening on the endpoint first, as the arm would: a certificate that is not the arm's (``host``:
#: from the right CA, but not one that may serve) or plain TCP. It counts the commands that reach it.
FAKE_ARM = r"""
import json, signal, sys, threading, zenoh
from hypergoal.drivers.arm_config import ZenohLink, ZenohTls
from hypergoal.drivers.zenoh_session import open_session
endpoint, keys, robot_id = sys.argv[1:4]
tls = ZenohTls(keys, "host", "host") if endpoint.startswith("tls/") else None
session = open_session(ZenohLink(endpoint, 100, 500, tls), listen=True)
got = []
sub = session.declare_subscriber(f"hypergoal/{robot_id}/cmd/joints", lambda s: got.append(1))
token = session.liveliness().declare_token(f"hypergoal/{robot_id}/alive/arm")
print("listening", flush=True)
stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
stop.wait(120)
print(json.dumps({"commands": len(got)}), flush=True)
token.undeclare()
sub.undeclare()
session.close()
"""

#: a commander holding the lease: wait_ready, then joint targets at home at 50 Hz until killed
HOLDER = r"""
import sys, time
from hypergoal.drivers.registry import open_arm
from hypergoal.robot import load_robot
arm = open_arm(sys.argv[1])
arm.connect()
arm.wait_ready(20)
print(f"ready {arm.source:08x}", flush=True)
home = load_robot("panda").home_rad
while True:
    arm.send(home, 1.0)
    time.sleep(0.02)
"""


def observer(config: Path):
    """A client that reads the arm's state and ctl/* and never commands (no lease)."""
    arm = open_arm(config)
    arm.take_lease = False
    arm.connect()
    arm.wait_ready(WAIT_S)
    return arm


def joints(arm) -> np.ndarray:
    return arm.read_state().joint_pos_rad.copy()


def python(script: str, *args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", script, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **kwargs)


@pytest.fixture(scope="module")
def bridge(tmp_path_factory):
    proc = BridgeProcess(write_arm_config(tmp_path_factory.mktemp("auth"), "zenoh", "auth0"), "zenoh").start()
    yield proc
    assert proc.stop() == 0, proc.log()


@pytest.fixture
def watch(bridge):
    """An observer on the bridge, the arm reset to reach d0 seed 0 and at home."""
    arm = observer(bridge.config)
    arm.reset_scene("reach", "d0", 0)
    wait_for(lambda: not arm.arm_estopped and np.allclose(joints(arm), HOME, atol=1e-3), "the reset arm at home")
    yield arm
    arm.close()


def test_a_configured_tls_link_is_mutual_tls_with_deny_by_default_access_control(bridge, zenoh_keys):
    link = load_arm_config(bridge.config).zenoh
    assert link.endpoint.startswith("tls/") and link.secure
    from hypergoal.drivers.zenoh_session import arm_access_control, session_config

    arm_side = json.loads(session_config(link, listen=True).get_json("access_control"))  # as Zenoh read it
    assert arm_side["enabled"] and arm_side["default_permission"] == "deny"
    assert [(r["id"], r["flows"]) for r in arm_side["rules"]] == \
        [(r["id"], r["flows"]) for r in arm_access_control("host")["rules"]]
    assert [(s["id"], s["cert_common_names"]) for s in arm_side["subjects"]] == [("peer", None), ("host", ["host"])]
    assert json.loads(session_config(link, listen=False).get_json("access_control"))["enabled"] is False
    tls = json.loads(session_config(link, listen=False).get_json("transport/link/tls"))
    assert tls["enable_mtls"] and tls["verify_name_on_connect"]
    assert tls["connect_certificate"] == str(zenoh_keys / "host.pem")
    assert tls["root_ca_certificate"] == str(zenoh_keys / "ca.pem")


@pytest.mark.parametrize("scheme", ["tcp", "tls"])
def test_a_peer_without_a_certificate_cannot_move_the_arm_nor_clear_its_estop(bridge, watch, zenoh_keys, scheme):
    endpoint = load_arm_config(bridge.config).zenoh.endpoint.replace("tls/", f"{scheme}/")
    before = watch.control("stats")
    stranger = python(STRANGER, endpoint, str(zenoh_keys / "ca.pem"), "auth0", json.dumps(RAISED.tolist()))
    out, err = stranger.communicate(timeout=60)
    assert stranger.returncode == 0, err
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen == {"peers": 0, "reset_replies": 0}  # its session never opened
    assert np.allclose(joints(watch), HOME, atol=1e-3)
    after = watch.control("stats")
    assert after["commands_received"] == before["commands_received"]
    assert "zenoh:00005eed" not in after["sources"] and after["lease"]["refused_total"] == 0

    # e-stopped, the stranger's ctl/reset does not clear it
    estop = subprocess.run([sys.executable, "-m", "hypergoal.drivers.estop", "--robot", str(bridge.config)],
                           capture_output=True, text=True, timeout=60)
    assert estop.returncode == 0, estop.stderr
    wait_for(lambda: watch.arm_estopped, "the arm to report the e-stop")
    stranger = python(STRANGER, endpoint, str(zenoh_keys / "ca.pem"), "auth0", json.dumps(RAISED.tolist()))
    assert json.loads(stranger.communicate(timeout=60)[0].strip().splitlines()[-1])["peers"] == 0
    time.sleep(0.1)  # a few ticks for a reset that got through to show
    assert watch.control("stats")["estopped"] and watch.arm_estopped
    assert np.allclose(joints(watch), HOME, atol=1e-3)


def test_a_peer_with_its_own_certificate_may_estop_but_not_command_or_reset(bridge, watch, zenoh_keys):
    made = subprocess.run([sys.executable, "-m", "hypergoal.drivers.keys", "issue", "panel", str(zenoh_keys)],
                          capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    link = load_arm_config(bridge.config).zenoh
    before = watch.control("stats")
    panel = open_session(link, identity="panel")
    try:
        pub = panel.declare_publisher(watch.keys.cmd_joints)
        for seq in range(1, 51):
            pub.put(encode_joints(Kind.JOINT_COMMAND, RAISED, 1.0, source=0xAB, seq=seq, stamp_ns=time.monotonic_ns()))
            time.sleep(0.02)
        assert list(panel.get(watch.keys.ctl("reset"), timeout=1.0)) == []  # refused by the arm's access control
        info = [r.ok for r in panel.get(watch.keys.ctl("info"), timeout=5.0) if r.ok is not None]
        assert len(info) == 1  # reading is allowed: the session is open
    finally:
        panel.close()
    after = watch.control("stats")
    assert after["commands_received"] == before["commands_received"] and "zenoh:000000ab" not in after["sources"]
    assert np.allclose(joints(watch), HOME, atol=1e-3)

    estop = subprocess.run([sys.executable, "-m", "hypergoal.drivers.estop", "--robot", str(bridge.config),
                            "--identity", "panel"], capture_output=True, text=True, timeout=60)
    assert estop.returncode == 0, estop.stderr
    wait_for(lambda: watch.arm_estopped, "the arm to report the panel's e-stop")
    assert watch.control("stats")["estops"] == before["estops"] + 1


@pytest.mark.parametrize("impostor", ["host", "plain"])
def test_an_impostor_arm_without_the_arms_certificate_gets_no_command_and_the_runtime_exits_1(tmp_path, impostor):
    config = write_arm_config(tmp_path, "zenoh", "fake0", ready_timeout_s=4.0)
    link = load_arm_config(config).zenoh
    endpoint = link.endpoint if impostor == "host" else link.endpoint.replace("tls/", "tcp/")
    fake = python(FAKE_ARM, endpoint, os.environ["HYPERGOAL_KEYS"], "fake0")
    try:
        assert fake.stdout.readline().strip() == "listening", fake.stderr.read()
        run = subprocess.run([*RUN, "--robot", str(config), "--max-steps", "20"], capture_output=True, text=True,
                             timeout=120)
    finally:
        fake.terminate()
        out, err = fake.communicate(timeout=20)
    assert run.returncode == 1, run.stderr
    error = json.loads(run.stdout.strip().splitlines()[-1])["error"]
    assert "was not ready" in error and "presents the arm's certificate arm.pem" in error
    assert "Traceback" not in run.stderr
    assert json.loads(out.strip().splitlines()[-1]) == {"commands": 0}, err


def test_one_commander_at_a_time_until_it_exits(bridge, watch):
    holder = python(HOLDER, str(bridge.config))
    second = None
    try:
        line = holder.stdout.readline().split()
        assert line[:1] == ["ready"], holder.stderr.read()
        holder_source = f"zenoh:{line[1]}"
        wait_for(lambda: watch.control("stats")["lease"]["holder"] is not None, "the lease granted")
        assert watch.control("stats")["lease"]["holder"]["source"] == holder_source

        # a second hypergoal-run: refused at wait_ready with one sentence, exit 1, nothing moved
        run = subprocess.run([*RUN, "--robot", str(bridge.config), "--max-steps", "20"], capture_output=True,
                             text=True, timeout=120)
        assert run.returncode == 1, run.stderr
        error = json.loads(run.stdout.strip().splitlines()[-1])["error"]
        assert "is commanded by another host" in error and "Traceback" not in run.stderr
        with pytest.raises(ArmError, match="ctl/reset is only for the host that holds the command lease"):
            watch.control("reset", {"seed": 1})  # another host's session: it may read, not reset
        assert watch.control("stats")["seed"] == 0

        # a second host publishing straight onto cmd/joints (the host's certificate, its own source): refused, counted
        before = watch.control("stats")
        session = open_session(load_arm_config(bridge.config).zenoh)
        try:
            pub = session.declare_publisher(watch.keys.cmd_joints)
            wait_for(lambda: pub.matching_status.matching, "a route for the second host's commands")
            for seq in range(1, 51):
                pub.put(encode_joints(Kind.JOINT_COMMAND, RAISED, 1.0, source=0xBAD, seq=seq,
                                      stamp_ns=time.monotonic_ns()))
                time.sleep(0.02)
            wait_for(lambda: watch.control("stats")["lease"]["refused"].get("zenoh:00000bad", 0) == 50,
                     "50 refused commands counted")
        finally:
            session.close()
        after = watch.control("stats")
        assert after["sources"][holder_source]["received"] > before["sources"][holder_source]["received"]
        assert "zenoh:00000bad" not in after["sources"]  # none entered the command gate
        assert np.allclose(joints(watch), HOME, atol=1e-3)  # the holder's targets, not the second host's

        # the holder dies without closing anything: its liveliness goes, and with it the lease
        holder.kill()
        holder.wait(10)
        wait_for(lambda: watch.control("stats")["lease"]["holder"] is None, "the lease to end with its holder")
        second = open_arm(bridge.config)
        second.connect()
        second.wait_ready(WAIT_S)
        target = HOME + np.array([0.3, 0, 0, 0, 0, 0, 0])
        for _ in range(40):
            second.send(target, 1.0)
            time.sleep(0.02)
        wait_for(lambda: abs(joints(watch)[0] - 0.3) < 0.05, "the new holder's target")
    finally:
        holder.kill()
        holder.communicate(timeout=10)
        if second is not None:
            second.close()


def test_plain_tcp_needs_insecure_which_warns_at_every_start(tmp_path):
    config = write_arm_config(tmp_path, "zenoh", "plain0", ready_timeout_s=1.0)
    raw = yaml.safe_load(config.read_text())
    raw["zenoh"]["endpoint"] = f"tcp/127.0.0.1:{free_port()}"
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="is unauthenticated.*pass --insecure"):
        load_arm_config(plain)
    assert load_arm_config(config, insecure=True).zenoh.endpoint.startswith("tcp/")
    refused = subprocess.run([*RUN, "--robot", str(plain)], capture_output=True, text=True, timeout=120)
    assert refused.returncode == 1 and "pass --insecure" in refused.stdout and "Traceback" not in refused.stderr
    run = subprocess.run([*RUN, "--robot", str(config), "--insecure"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 1 and "plain TCP (--insecure): no authentication" in run.stderr  # no arm there

    bridge = BridgeProcess(config, "zenoh")
    bridge.proc = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", "zenoh",
                                    "--config", str(config), "--task", "reach", "--insecure"],
                                   stdout=open(bridge.log_path, "wb"), stderr=subprocess.STDOUT)
    try:
        wait_for(lambda: "serving plain0" in bridge.log(), "the insecure bridge to serve")
        assert "plain TCP (--insecure): no authentication" in bridge.log()
        arm = open_arm(load_arm_config(config, insecure=True))
        with arm:
            arm.wait_ready(WAIT_S)
            assert arm.info["robot_id"] == "plain0"
    finally:
        assert bridge.stop() == 0, bridge.log()


def test_a_missing_key_file_is_one_sentence_naming_hypergoal_keys(tmp_path):
    empty = tmp_path / "nokeys"
    env = {**os.environ, "HYPERGOAL_KEYS": str(empty)}
    config = write_arm_config(tmp_path, "zenoh", "nokeys0")
    for command in ([*RUN, "--robot", str(config)],
                    [sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", "zenoh", "--config",
                     str(config)]):
        proc = subprocess.run(command, capture_output=True, text=True, timeout=120, env=env)
        text = proc.stdout + proc.stderr
        assert proc.returncode == 1 and f"{empty / 'ca.pem'} does not exist; run hypergoal-keys init {empty}" in text
        assert "Traceback" not in text


def test_hypergoal_keys_init_refuses_to_replace_a_ca_and_issues_only_names_it_can(tmp_path):
    keys = [sys.executable, "-m", "hypergoal.drivers.keys"]
    first = subprocess.run([*keys, "init", str(tmp_path / "k"), "--json"], capture_output=True, text=True, timeout=60)
    assert first.returncode == 0, first.stderr
    assert sorted(p.name for p in (tmp_path / "k").iterdir()) == ["arm.key", "arm.pem", "ca.key", "ca.pem",
                                                                "host.key", "host.pem"]
    assert oct((tmp_path / "k" / "host.key").stat().st_mode & 0o777) == "0o600"
    ca = (tmp_path / "k" / "ca.pem").read_bytes()
    again = subprocess.run([*keys, "init", str(tmp_path / "k")], capture_output=True, text=True, timeout=60)
    assert again.returncode == 1 and "pass --force" in again.stderr and (tmp_path / "k" / "ca.pem").read_bytes() == ca
    bad = subprocess.run([*keys, "issue", "Bad Name", str(tmp_path / "k")], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "not an identity name" in bad.stderr

    from cryptography import x509
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    arm = x509.load_pem_x509_certificate((tmp_path / "k" / "arm.pem").read_bytes())
    host = x509.load_pem_x509_certificate((tmp_path / "k" / "host.pem").read_bytes())
    assert arm.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value == "arm"
    names = arm.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "localhost" in names.get_values_for_type(x509.DNSName)
    assert ExtendedKeyUsageOID.SERVER_AUTH in arm.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
    assert list(host.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value) == \
        [ExtendedKeyUsageOID.CLIENT_AUTH]  # the host's certificate cannot serve: it cannot stand in for the arm


def test_the_lease_follows_one_session_and_lets_ros2_in_only_while_its_holder_is_quiet():
    from hypergoal.sim_bridge.command_lease import CommandLease, LeaseRefused

    lease = CommandLease("arm0", command_timeout_s=0.25)
    assert not lease.admits("zenoh:00000001", 0)  # nobody holds it: native commands are refused
    assert lease.admits("ros2:ab", 0) and lease.admits("can:host", 0)
    assert lease.request("s1", "zenoh:00000001", now_ns=0) == {"granted": False, "retry": True, "session": "s1"}
    lease.client_alive("s1", True)
    assert lease.request("s1", "zenoh:00000001", now_ns=0)["granted"]
    lease.client_alive("s2", True)
    with pytest.raises(LeaseRefused, match=r"commanded by another host \(session s1, for 2.0 s\)"):
        lease.request("s2", "zenoh:00000002", now_ns=2_000_000_000)
    assert lease.admits("zenoh:00000001", 10**9) and not lease.admits("zenoh:00000002", 10**9)
    assert not lease.admits("ros2:ab", 10**9 + 250_000_000)  # the holder commanded 0.25 s ago
    assert lease.admits("ros2:ab", 10**9 + 250_000_001)
    assert lease.admits_control("zenoh:00000001") and not lease.admits_control("zenoh:00000002")
    assert lease.stats()["refused"] == {"zenoh:00000001": 1, "zenoh:00000002": 1, "ros2:ab": 1}

    lease.client_alive("s1", True)  # a token re-declared under the holder's name ...
    lease.connected({"s2"})  # ... does not keep a session that is no longer connected
    assert lease.holder is None and lease.request("s2", "zenoh:00000002")["granted"]
    lease.client_alive("s2", False)
    assert lease.holder is None and lease.stats()["granted"] == 2 and lease.stats()["refused_total"] == 3
