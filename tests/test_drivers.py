"""The Zenoh and CAN arms against the bridge in its own process (real Zenoh sessions, python-can's stock socketcand
client), the registry, and the OpenCV camera (with a mocked VideoCapture: no USB camera here)."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from hypergoal.drivers.arm import ArmError
from hypergoal.drivers.arm_config import CameraSettings, load_arm_config
from hypergoal.drivers.camera import OpenCVCamera
from hypergoal.drivers.can_arm import CanArm
from hypergoal.drivers.registry import open_arm
from hypergoal.drivers.zenoh_arm import ZenohArm
from hypergoal.errors import ConfigError
from hypergoal.robot import load_robot
from tests.bridge_fixtures import TRANSPORTS, BridgeProcess, ready_arm, wait_for, wait_states, write_arm_config

PANDA = load_robot("panda")
HOME = np.asarray(PANDA.home_rad)


@pytest.fixture(scope="module", params=TRANSPORTS)
def bridge(request, tmp_path_factory):
    path = write_arm_config(tmp_path_factory.mktemp(request.param), request.param, f"drv_{request.param}")
    proc = BridgeProcess(path, request.param).start()
    yield proc
    proc.stop()


@pytest.fixture
def arm(bridge):
    yield from ready_arm(bridge)


def stats_of(arm) -> dict:
    return arm.control("stats")


def new_source(before: dict, after: dict) -> dict:
    new = set(after["sources"]) - set(before["sources"])
    assert len(new) == 1, (before["sources"], after["sources"])
    return after["sources"][new.pop()]


# -- registry and config -----------------------------------------------------------------------------------------------
def test_registry_builds_arms_by_name_and_plugs_in_the_callers_drivers():
    assert isinstance(open_arm("zenoh"), ZenohArm) and isinstance(open_arm("can"), CanArm)
    assert open_arm("zenoh", robot_id="other").keys.state_joints == "hypergoal/other/state/joints"
    with pytest.raises(ConfigError, match="arms are: can, sim, zenoh"):
        open_arm("nosuch")
    with pytest.raises(ConfigError, match="drivers are: can, zenoh"):
        open_arm("sim")
    made = []
    arm = open_arm("sim", drivers={"sim": lambda cfg: made.append(cfg) or "sim-arm"})
    assert arm == "sim-arm" and made[0].robot.joint_names == PANDA.joint_names


@pytest.mark.parametrize("change, message", [
    ({"zenoh": {"endpoint": "127.0.0.1:7447"}}, "must look like tls/127.0.0.1:7447"),
    ({"description": "nosuchrobot"}, "no robot named .nosuchrobot."),
    ({"command_timeout_s": -1}, "must be positive"),
    ({"camera": {"source": "usb"}}, "sources are: zenoh, opencv"),
])
def test_bad_arm_configs_are_refused_with_a_sentence(tmp_path, change, message):
    with pytest.raises(ConfigError, match=message):
        load_arm_config(write_arm_config(tmp_path, "zenoh", "x", **change))


def test_a_config_without_what_the_driver_needs_is_refused(tmp_path):
    path = tmp_path / "bare.yaml"
    path.write_text("driver: zenoh\ndescription: panda\n")
    with pytest.raises(ConfigError, match="needs camera"):
        open_arm(path)


# -- camera ------------------------------------------------------------------------------------------------------------
class FakeCapture:
    """Stands in for cv2.VideoCapture (no USB camera on this machine): BGR frames whose blue channel counts up."""

    def __init__(self, opened=True, fail_first=0):
        self.opened, self.fail_left, self.count, self.props = opened, fail_first, 0, {}

    def isOpened(self):
        return self.opened

    def set(self, prop, value):
        self.props[prop] = value
        return True

    def read(self):
        time.sleep(0.002)
        if self.fail_left:
            self.fail_left -= 1
            return False, None
        self.count += 1
        bgr = np.zeros((6, 8, 3), np.uint8)
        bgr[..., 0] = self.count % 256
        bgr[..., 2] = 200
        return True, bgr

    def release(self):
        self.opened = False


def test_opencv_camera_delivers_rgb_frames_and_survives_read_failures():
    import cv2

    fake = FakeCapture(fail_first=5)
    cam = OpenCVCamera(CameraSettings("wrist", "opencv", 0, 640, 480, 30.0), capture_factory=lambda dev: fake).start()
    try:
        assert fake.props == {cv2.CAP_PROP_FRAME_WIDTH: 640, cv2.CAP_PROP_FRAME_HEIGHT: 480, cv2.CAP_PROP_FPS: 30}
        wait_for(lambda: cam.latest() is not None and cam.latest().seq >= 3, "three frames")
        frame = cam.latest()
        assert frame.image.shape == (6, 8, 3) and frame.image.dtype == np.uint8
        assert (frame.image[..., 0] == 200).all() and (frame.image[..., 2] == frame.image[0, 0, 2]).all()  # BGR->RGB
        assert cam.read_failures == 5 and frame.source_stamp_ns == frame.stamp_ns
    finally:
        cam.close()
    assert not fake.opened


def test_a_camera_that_cannot_be_opened_is_an_arm_error():
    with pytest.raises(ArmError, match="could not be opened"):
        OpenCVCamera(CameraSettings("wrist", "opencv", 3), lambda dev: FakeCapture(opened=False)).start()


# -- against the bridge process ----------------------------------------------------------------------------------------
def test_state_and_frames_arrive(arm):
    first_state, first_frame = arm.read_state(), arm.read_image()
    wait_states(arm, 3)
    state, frame = arm.read_state(), arm.read_image()
    assert state.joint_pos_rad.shape == (7,) and np.allclose(state.joint_pos_rad, HOME, atol=1e-3)
    assert state.gripper == pytest.approx(1.0, abs=0.02) and state.stamp_ns > first_state.stamp_ns
    assert frame.image.shape == (128, 128, 3) and frame.image.dtype == np.uint8 and frame.image.std() > 5
    assert frame.seq > first_frame.seq and 0 < frame.source_stamp_ns <= frame.stamp_ns
    assert arm.link_alive and arm.env_success() is False


def test_commands_arrive_in_order_without_gaps_and_move_the_arm(arm):
    before = stats_of(arm)
    target = HOME.copy()
    target[0] = 0.3
    sent = [arm.send(target, 0.5) for _ in range(30) if time.sleep(0.01) is None]
    assert [s.seq for s in sent] == list(range(1, 31)) and np.allclose(sent[-1].joint_targets_rad, target, atol=1e-6)
    wait_for(lambda: arm.read_state().joint_pos_rad[0] > 0.1, "joint1 moving toward its target")
    source = new_source(before, stats_of(arm))
    assert source == {"received": 30, "missing": 0, "out_of_order": 0, "first_seq": 1, "last_seq": 30}
    assert arm.drops.total == 0


def test_an_estop_from_a_third_process_stops_the_arm_at_once(arm, bridge):
    start = time.monotonic()

    def ramp() -> np.ndarray:  # joint1 target moving at 0.3 rad/s, however long the e-stop tool takes to start
        target = HOME.copy()
        target[0] = min(2.8, 0.3 * (time.monotonic() - start))
        arm.send(target, 1.0)
        return target

    wait_for(lambda: ramp() is not None and arm.read_state().joint_pos_rad[0] > 0.05, "joint1 moving", poll_s=0.02)
    tool = subprocess.Popen([sys.executable, "-m", "hypergoal.drivers.estop", "--robot", str(bridge.config)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wait_for(lambda: ramp() is not None and arm.estopped, "the client to see the e-stop", poll_s=0.02)
    assert tool.wait(20) == 0, tool.stdout.read()
    wait_states(arm, 2)  # the arm decelerates within a tick of the e-stop
    stopped_at = arm.read_state().joint_pos_rad[0]
    for _ in range(10):  # the client keeps commanding: ignored
        target = ramp()
        wait_states(arm, 1)
    assert arm.read_state().joint_pos_rad[0] == pytest.approx(stopped_at, abs=0.01)
    assert target[0] > stopped_at + 0.1
    assert arm.arm_estopped and arm.holding and stats_of(arm)["estopped"]
    arm.reset_scene("reach", "d0", 0)
    wait_for(lambda: not arm.estopped, "the e-stop cleared by ctl/reset")


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_client_started_first_waits_loses_nothing_and_sees_the_bridge_die(tmp_path, transport):
    path = write_arm_config(tmp_path, transport, f"early_{transport}")
    arm = open_arm(path)
    arm.connect()
    bridge = BridgeProcess(path, transport)
    try:
        with pytest.raises(ArmError, match="was not ready within 0.3 s") as err:
            arm.wait_ready(0.3)
        missing = {"zenoh": "a route for hypergoal/early_zenoh/cmd/estop", "can": "the arm's heartbeat"}[transport]
        assert missing in str(err.value)  # its own e-stop subscriber is no route to the arm
        bridge.start()
        arm.wait_ready(20)
        for _ in range(20):
            arm.send(HOME, 1.0)
            time.sleep(0.01)
        wait_for(lambda: arm.control("stats")["commands_received"] == 20, "20 commands at the bridge")
        (source,) = arm.control("stats")["sources"].values()
        assert source == {"received": 20, "missing": 0, "out_of_order": 0, "first_seq": 1, "last_seq": 20}
        bridge.kill()
        wait_for(lambda: not arm.link_alive, "the client to notice the bridge is gone", timeout_s=5)
        last = arm.read_state()
        time.sleep(0.5)  # ten control periods: no new state may arrive from a dead arm
        assert arm.read_state() is last
    finally:
        bridge.kill()
        t0 = time.monotonic()
        arm.close()
        assert time.monotonic() - t0 < 3


def test_a_query_zenoh_times_out_reads_as_no_reply_not_as_a_refusal():
    """Zenoh answers a query whose queryable is too slow with its own error reply (b'Timeout', not the arm's wire
    format); the driver must say no reply came, with the fix, not that the arm refused (real Zenoh session)."""
    import zenoh

    from hypergoal.drivers.zenoh_session import query
    from hypergoal.wire import DropCounter

    config = zenoh.Config()
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    session = zenoh.open(config)
    try:
        slow = session.declare_queryable("test_timeout/ctl/info", lambda q: time.sleep(1.0))
        with pytest.raises(ArmError, match=r"no reply to test_timeout/ctl/info within 0.2 s"):
            query(session, "test_timeout/ctl/info", None, 0.2, DropCounter())
        slow.undeclare()
    finally:
        session.close()
