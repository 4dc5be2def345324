"""The runtime does not trust joint feedback blindly (docs/runtime.md, safety): each command's step is bounded
against the last command as well as the measured state, implausible feedback (a joint faster than the arm can
move, or far from its last command) stops the run with exit 4, and so does an arm that reports it stopped following
this host (HOST_LOST, or holding while commanded).

Over real processes: hypergoal-bridge serves a CAN bus (socketcand), hypergoal-run drives its arm, and a second
socketcand client injects spoofed feedback frames (CAN has no sender authentication) or a disable; the test's own
bus client sees every frame, the runtime's commands and the arm's real feedback, as any node on the bus does."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
from pathlib import Path

import can
import numpy as np
import pytest
import yaml

from hypergoal.can_wire import CanId, Group, GroupAssembler, decode_frame, encode_enable_frame, encode_group
from hypergoal.config import load_runtime_settings
from hypergoal.drivers.arm_config import load_arm_config
from hypergoal.export.bundle import export_bundle
from hypergoal.robot import load_robot
from hypergoal.runtime.safety import FeedbackCheck, SafetyFilter
from hypergoal.wire import WireError
from tests.bridge_fixtures import WAIT_S, BridgeProcess, wait_for, write_arm_config
from tests.export_fixtures import make_checkpoint
from tests.test_hil import Runtime

PANDA = load_robot("panda")
HOME = np.asarray(PANDA.home_rad)
SETTINGS = load_runtime_settings()
RATE_HZ = 20.0
#: the runtime's step bound per tick at its rate (config/runtime.yaml), the same the runtime computes
MAX_STEP_RAD = PANDA.joint_velocity_max_rad_s * SETTINGS.max_step_fraction / RATE_HZ
SPOOF_J1_RAD = -0.7  # joint 1's spoofed position (the small bundle turns the real joint 1 from 0 the other way)
JOINT_LSB_RAD = 1e-6


def _filter() -> SafetyFilter:
    return SafetyFilter.for_robot(PANDA, RATE_HZ, max_step_fraction=SETTINGS.max_step_fraction,
                                  joint_limit_margin_rad=SETTINGS.joint_limit_margin_rad)


def _check(safety: SafetyFilter) -> FeedbackCheck:
    return FeedbackCheck.for_robot(PANDA, RATE_HZ, safety, feedback_speed_fraction=SETTINGS.feedback_speed_fraction,
                                   tracking_error_max_steps=SETTINGS.tracking_error_max_steps)


def test_a_spoofed_measurement_cannot_move_a_command_beyond_one_step_from_the_last():
    f, out = _filter(), np.zeros(7)
    real = HOME.copy()
    f.filter(real + 0.01, 1.0, real, 1.0, out)
    last = out.copy()
    spoofed = real.copy()
    spoofed[0] = SPOOF_J1_RAD
    f.filter(spoofed, 1.0, spoofed, 1.0, out)  # the policy follows the spoofed state
    # before: to within one step of the spoofed -0.7 rad; now within one step of the last command
    assert abs(out[0] - last[0]) <= MAX_STEP_RAD[0] + 1e-12 and out[0] == pytest.approx(last[0])
    assert f.counts["implausible_feedback"] == 1
    np.testing.assert_allclose(f.last_rad, out)


def test_the_step_is_bounded_by_the_last_command_and_the_measurement_together():
    f, out = _filter(), np.zeros(7)
    here = HOME.copy()
    f.filter(here + 1.0, 1.0, here, 1.0, out)  # the first: one step from the measurement
    np.testing.assert_allclose(out, here + MAX_STEP_RAD)
    lagging = here + 0.3 * MAX_STEP_RAD  # the arm lags its command
    f.filter(here + 1.0, 1.0, lagging, 1.0, out)  # one step from the measurement, also within one of the last
    np.testing.assert_allclose(out, lagging + MAX_STEP_RAD)
    ahead = out + 0.9 * MAX_STEP_RAD  # a measurement ahead of the command: the command bounds the step
    before = out.copy()
    f.filter(here + 1.0, 1.0, ahead, 1.0, out)
    np.testing.assert_allclose(out, before + MAX_STEP_RAD)
    assert f.counts["implausible_feedback"] == 0 and f.counts["max_step"] == 3


def test_feedback_faster_than_the_arm_or_far_from_the_command_is_refused_in_one_sentence():
    f = _filter()
    check = _check(f)
    period_ns = int(1e9 / RATE_HZ)
    assert check.check(HOME, 0, None) is None
    moving = HOME + 0.05  # 1 rad/s: the simulated arm reaches at most 0.46 of its velocity limit
    assert check.check(moving, period_ns, HOME + 0.1) is None
    jumped = moving.copy()
    jumped[0] = SPOOF_J1_RAD
    reason = check.check(jumped, 2 * period_ns, moving + 0.05)
    assert reason.startswith("the measured joint1 moved 0.750 rad in 0.050 s, faster than the arm can")
    assert "spoofed" in reason and reason.count(".") <= 4  # one sentence (decimals aside)
    slow = _check(f)
    assert slow.check(HOME, 0, None) is None
    far = HOME + 0.01
    far[3] -= 2.5 * MAX_STEP_RAD[3]  # drifted away from where it was commanded, slowly enough
    for k in range(1, 20):
        reason = slow.check(HOME + (far - HOME) * k / 19, k * 10 * period_ns, HOME)
    assert reason is not None and reason.startswith("the measured joint4 is ")
    assert "from its last command" in reason


# -- over real processes ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bundle(tmp_path_factory) -> Path:
    """A small untrained G-variant bundle: it never reaches its goal and keeps the arm moving at the step limit."""
    root = tmp_path_factory.mktemp("trust_bundle")
    ckpt = make_checkpoint(root / "goal.pt", "goal", seed=3)
    export_bundle(ckpt, root / "goal", epsilon=1e-6, log=lambda *_: None)
    return root / "goal"


@pytest.fixture
def bridge(tmp_path):
    config = write_arm_config(tmp_path, "can", "trust")
    proc = BridgeProcess(config, "can").start()
    try:
        can_config = load_arm_config(config).can
        wait_for(lambda: _accepts(can_config.host, can_config.port), "the bridge's socketcand endpoint", poll_s=0.1)
        yield proc
    finally:  # also when it never came up: no bridge outlives the test
        proc.stop()


def _accepts(host: str, port: int) -> bool:
    try:
        socket.create_connection((host, port), timeout=0.2).close()
        return True
    except OSError:
        return False


class BusWatch:
    """The test's node on the bus: every frame, assembled into the runtime's commands and the arm's feedback
    (frames equal to ``spoofed`` are the spoofer's and left out of the feedback)."""

    def __init__(self, config_path: Path, spoofed: set[tuple[int, bytes]]):
        config = load_arm_config(config_path)
        self.bus = can.Bus(interface="socketcand", channel=config.can.channel, host=config.can.host,
                           port=config.can.port, tcp_tune=True)
        self.spoofed = spoofed
        self.commands: list[np.ndarray] = []
        self.feedback: list[tuple[int, np.ndarray]] = []
        self.spoof_seen = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        cmd, fb = GroupAssembler(Group.COMMAND, 7), GroupAssembler(Group.FEEDBACK, 7)
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.1)
            if msg is None:
                continue
            frame = (msg.arbitration_id, bytes(msg.data))
            if frame in self.spoofed:
                self.spoof_seen += 1
                continue
            try:
                decoded = decode_frame(*frame)
                command, state = cmd.feed(decoded), fb.feed(decoded)
            except WireError:
                continue
            if command is not None:
                self.commands.append(command.joints_rad)
            if state is not None:
                self.feedback.append((len(self.commands), state.joints_rad))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.bus.shutdown()


SPOOFER = r"""
import sys, time, can, numpy as np
from hypergoal.can_wire import Group, encode_group
from hypergoal.robot import load_robot
bus = can.Bus(interface="socketcand", channel="can0", host=sys.argv[1], port=int(sys.argv[2]), tcp_tune=True)
joints = np.array(load_robot("panda").home_rad, float)
joints[0] = float(sys.argv[3])
print("up", flush=True)
sys.stdin.readline()
for k in range(100):  # 1 s of spoofed feedback groups at 100 Hz, seq 30000 on
    for can_id, data in encode_group(Group.FEEDBACK, joints, 1.0, 30000 + k):
        bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
    time.sleep(0.01)
print("sent", flush=True)
bus.shutdown()
"""


def _spoofed_frames() -> set[tuple[int, bytes]]:
    joints = HOME.copy()
    joints[0] = SPOOF_J1_RAD
    return {frame for k in range(100) for frame in encode_group(Group.FEEDBACK, joints, 1.0, 30000 + k)}


def test_spoofed_can_feedback_stops_the_runtime_and_never_moves_the_arm_beyond_one_step(bridge, bundle):
    config = load_arm_config(bridge.config)
    watch = BusWatch(bridge.config, _spoofed_frames())
    spoofer = subprocess.Popen([sys.executable, "-c", SPOOFER, config.can.host, str(config.can.port),
                                str(SPOOF_J1_RAD)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    run = None
    try:
        assert spoofer.stdout.readline().strip() == "up"
        run = Runtime(bridge.config, bundle, "--max-steps", 600)
        wait_for(lambda: len(watch.commands) >= 10, "10 commands from the runtime on the bus")
        spoof_at = len(watch.commands)
        spoofer.stdin.write("go\n")
        spoofer.stdin.flush()
        summary = run.summary(timeout_s=WAIT_S)
        wait_for(lambda: len(watch.feedback) > 0 and watch.feedback[-1][0] == len(watch.commands)
                 and sum(1 for n, _ in watch.feedback if n == len(watch.commands)) >= 10, "the arm at rest after")
    finally:
        if run is not None:
            run.kill()
        spoofer.kill()
        watch.close()
    assert run.proc.returncode == 4, (summary, run.stderr)
    assert summary["result"] == "safety_stop" and "feedback is implausible" in summary["reason"]
    assert summary["safety"]["implausible_feedback"] >= 1 and watch.spoof_seen > 0
    commands = np.array(watch.commands)
    assert len(commands) > spoof_at
    # every command stays within one step of the one before (none follows the spoofed state)
    steps = np.abs(np.diff(commands, axis=0))
    assert np.all(steps <= MAX_STEP_RAD + 2 * JOINT_LSB_RAD), steps.max(axis=0)
    assert commands[:, 0].min() > SPOOF_J1_RAD + 3 * MAX_STEP_RAD[0]
    # the real arm: its measured motion per tick within the step bound, and it ends within one step of the last
    # command sent before the spoof reached the runtime
    real = np.array([joints for _, joints in watch.feedback])
    assert np.all(np.abs(np.diff(real, axis=0)) <= MAX_STEP_RAD + 1e-3)
    assert np.all(np.abs(real[-1] - commands[-1]) <= MAX_STEP_RAD)
    assert real[:, 0].min() > SPOOF_J1_RAD + 3 * MAX_STEP_RAD[0]


def _runtime_config(bridge: BridgeProcess, **changes) -> Path:
    """The bridge's arm config with ``changes`` (the runtime's copy of it)."""
    raw = yaml.safe_load(bridge.config.read_text())
    raw.update(changes)
    path = bridge.config.with_name("runtime_" + bridge.config.name)
    path.write_text(yaml.safe_dump(raw))
    return path


def test_an_arm_that_lost_the_hosts_heartbeat_stops_the_runtime(bridge, bundle):
    # a host whose heartbeat is ten times too slow: the arm flags HOST_LOST while its commands still arrive
    period = load_arm_config(bridge.config).heartbeat_period_s
    run = Runtime(_runtime_config(bridge, heartbeat_period_s=10 * period), bundle, "--max-steps", 600)
    try:
        summary = run.summary(timeout_s=WAIT_S)
    finally:
        run.kill()
    assert run.proc.returncode == 4, (summary, run.stderr)
    assert summary["result"] == "safety_stop"
    assert summary["reason"].startswith("the arm reports it lost this host's heartbeat (HOST_LOST)")


def test_an_arm_disabled_by_another_node_stops_the_runtime(bridge, bundle):
    config = load_arm_config(bridge.config)
    watch = BusWatch(bridge.config, set())
    run = Runtime(bridge.config, bundle, "--max-steps", 600)
    try:
        wait_for(lambda: len(watch.commands) >= 10, "10 commands from the runtime on the bus")
        watch.bus.send(can.Message(arbitration_id=int(CanId.ENABLE), data=encode_enable_frame(False)[1],
                                   is_extended_id=False))
        summary = run.summary(timeout_s=WAIT_S)
    finally:
        run.kill()
        watch.close()
    assert run.proc.returncode == 4, (summary, run.stderr)
    assert summary["result"] == "safety_stop"
    assert summary["reason"] == (f"the arm has held position for {SETTINGS.stop_timeout_s:g} s while commanded (its "
                                 f"watchdog, a disable or a missed-command stop); it does not follow this host")
    assert summary["commands_sent"] >= 10 and config.robot_id == "trust"
