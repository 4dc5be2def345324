"""Hardware in the loop: hypergoal-bridge and hypergoal-run as two separate real processes, over Zenoh TCP loopback
and over CAN (python-can's socketcand client against the bridge's endpoint), on free 127.0.0.1 ports.

An episode runs to its end; every command the runtime says it sent (its --json ``commands_sent``) arrives at the
bridge in order, with no gaps from seq 1 (the bridge's ``ctl/stats``); a killed bridge stops the runtime with exit 4
after its stop timeout and leaves its recording intact; a killed runtime makes the bridge hold within its command
timeout; an e-stop from a third process stops the arm and the runtime at once; a runtime started before the bridge
waits and then loses nothing. A third client (the test's own arm driver) watches the bridge's joint state.
Waits end on handshakes or observed state, never on a fixed sleep.
"""

from __future__ import annotations

import json
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hypergoal.config import config_path, load_yaml
from hypergoal.drivers.arm import ArmError
from hypergoal.drivers.arm_config import load_arm_config
from hypergoal.drivers.registry import open_arm
from hypergoal.export.bundle import export_bundle
from hypergoal.runtime.goal import default_bundle
from hypergoal.runtime.recorder import read_steps
from tests.bridge_fixtures import TRANSPORTS, WAIT_S, BridgeProcess, wait_for, wait_states, write_arm_config
from tests.export_fixtures import make_checkpoint

ROOT = Path(__file__).resolve().parents[1]
GOAL = ROOT / "examples" / "pick_place" / "goal.png"
SCENE = json.loads((GOAL.parent / "goal.json").read_text())  # pick_place d0 seed 10002: the shipped bundle's example
SHIPPED = default_bundle("pick_place")  # the task's default in models/index.yaml
LOOP = load_yaml(config_path("runtime.yaml"))  # obs_timeout_s, stop_timeout_s of hypergoal-run
FRAME_BYTES = 128 * 128 * 3
#: slack on top of a timeout for process teardown (sessions, the recorder's plot and video) on this busy machine
SLACK_S = 2.5


@pytest.fixture(scope="module")
def bundle(tmp_path_factory) -> Path:
    """A small untrained G-variant bundle (θ once per goal: the cheapest step); it never reaches its goal, and its
    clipped commands keep the arm moving at the safety filter's step limit."""
    root = tmp_path_factory.mktemp("hil_bundle")
    ckpt = make_checkpoint(root / "goal.pt", "goal", seed=3)
    export_bundle(ckpt, root / "goal", epsilon=1e-6, log=lambda *_: None)
    return root / "goal"


class Runtime:
    """``python -m hypergoal.runtime.cli`` (hypergoal-run) on an arm config, with --json; output captured."""

    def __init__(self, config: Path, bundle: Path, *extra):
        self.proc = subprocess.Popen([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(GOAL), "--bundle",
                                      str(bundle), "--robot", str(config), "--json", *map(str, extra)],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.stderr, self.done = "", False

    def wait_exit(self, timeout_s: float = WAIT_S) -> float:
        """Poll until the process ends; returns when (time.monotonic()) it was seen gone."""
        wait_for(lambda: self.proc.poll() is not None, "hypergoal-run to exit", timeout_s=timeout_s, poll_s=0.005)
        return time.monotonic()

    def summary(self, timeout_s: float = WAIT_S) -> dict:
        out, self.stderr = self.proc.communicate(timeout=timeout_s)
        self.done = True
        lines = out.strip().splitlines()
        assert lines, f"hypergoal-run printed nothing (exit {self.proc.returncode}); stderr:\n{self.stderr}"
        return json.loads(lines[-1])

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        if not self.done:
            self.stderr, self.done = self.proc.communicate(timeout=10)[1], True


def observe(config: Path, bridge: BridgeProcess):
    """The third client: an arm driver of the bridge's transport that only reads state and queries ctl/*."""
    arm = open_arm(config)
    arm.take_lease = False  # it never commands: the runtime under test takes the command lease (docs/security.md)
    arm.connect()
    try:
        arm.wait_ready(WAIT_S)
    except ArmError:
        arm.close()
        pytest.fail(f"the bridge did not become ready; its log:\n{bridge.log()}")
    return arm


def new_source(before: dict, after: dict) -> tuple[str, dict] | None:
    """The one command sender the bridge learnt of between two ctl/stats replies (None while there is none)."""
    new = set(after["sources"]) - set(before["sources"])
    assert len(new) <= 1, (before["sources"], after["sources"])
    return (next(iter(new)), after["sources"][next(iter(new))]) if new else None


def received_from_new_source(arm, before: dict) -> int:
    found = new_source(before, arm.control("stats"))
    return found[1]["received"] if found else 0


def assert_every_command_arrived_in_order(arm, before: dict, sent: int) -> None:
    """The bridge got exactly ``sent`` commands from one new sender: seq 1..sent, in that order, nothing missing."""
    stats = arm.control("stats?arrivals")
    name, source = new_source(before, stats)
    assert source == {"received": sent, "missing": 0, "out_of_order": 0, "first_seq": 1, "last_seq": sent}
    assert [seq for who, seq, _ in stats["arrivals"] if who == name] == list(range(1, sent + 1))
    assert stats["seq_missing"] == before["seq_missing"] and stats["out_of_order"] == before["out_of_order"]


def joints(arm) -> np.ndarray:
    return np.array(arm.read_state().joint_pos_rad)


def assert_holds(arm, settle_ticks: int = 2, tolerance_rad: float = 0.005) -> np.ndarray:
    """After ``settle_ticks`` for the arm to come to rest at its hold target, its joints stay put for ten control
    ticks (half a second); returns where."""
    wait_states(arm, settle_ticks)
    held = joints(arm)
    wait_states(arm, 10)
    drift = np.abs(joints(arm) - held).max()
    assert drift < tolerance_rad, f"the joints moved {drift:.4f} rad while the arm should hold"
    return held


# -- one bridge per transport, shared by the tests that leave it running -------------------------------------------
@pytest.fixture(scope="module", params=TRANSPORTS)
def rig(request, tmp_path_factory):
    transport = request.param
    config = write_arm_config(tmp_path_factory.mktemp(f"hil_{transport}"), transport, f"hil_{transport}")
    bridge = BridgeProcess(config, transport).start()
    arm = observe(config, bridge)
    yield SimpleNamespace(transport=transport, config=config, bridge=bridge, arm=arm,
                          command_timeout_s=load_arm_config(config).command_timeout_s)
    arm.close()
    bridge.stop()


def fresh_scene(rig, task: str = "reach", difficulty: str = "d0", seed: int = 0) -> dict:
    """ctl/reset (clears an earlier test's e-stop); returns ctl/stats from before the next runtime starts."""
    rig.arm.reset_scene(task, difficulty, seed)
    wait_for(lambda: not rig.arm.estopped and rig.arm.holding, "the reset arm holding, not e-stopped")
    return rig.arm.control("stats")


def start_moving(rig, bundle: Path) -> tuple[Runtime, dict]:
    """A runtime on the small bundle (no end within the test), once the bridge has followed 10 of its commands
    and the arm visibly moves."""
    before = fresh_scene(rig)
    run = Runtime(rig.config, bundle, "--max-steps", 600)
    try:
        wait_for(lambda: received_from_new_source(rig.arm, before) >= 10, "10 commands from the runtime", poll_s=0.05)
        start = joints(rig.arm)
        wait_states(rig.arm, 2)
        assert np.abs(joints(rig.arm) - start).max() > 0.03, "the runtime should be moving the arm"
        assert not rig.arm.holding
    except BaseException:
        run.kill()
        raise
    return run, before


def test_an_episode_runs_to_its_end_and_every_command_arrives_in_order(rig, bundle):
    if rig.transport == "zenoh":  # the shipped model on its example scene reaches the goal: exit 0
        before = fresh_scene(rig, SCENE["task"], SCENE["difficulty"], SCENE["seed"])
        run = Runtime(rig.config, SHIPPED)
        summary = run.summary(timeout_s=60)
        assert run.proc.returncode == 0, (summary, run.stderr)
        assert summary["result"] == "goal" and summary["auto_success"] and summary["env_success"] is True
        assert rig.arm.control("success") == {"success": True}  # the bridge's own task check agrees
    else:  # the small bundle never reaches its goal: exit 3 after exactly --max-steps ticks
        before = fresh_scene(rig)
        run = Runtime(rig.config, bundle, "--max-steps", 40)
        summary = run.summary()
        assert run.proc.returncode == 3, (summary, run.stderr)
        assert summary["result"] == "timeout" and summary["steps"] == 40 and summary["env_success"] is False
    assert summary["robot"] == str(rig.config)
    assert summary["commands_sent"] == summary["steps"] > 20  # one command per tick, holds included
    assert_every_command_arrived_in_order(rig.arm, before, summary["commands_sent"])


def test_killing_the_runtime_makes_the_bridge_hold_within_its_command_timeout(rig, bundle):
    run, before = start_moving(rig, bundle)
    run.proc.kill()
    killed = time.monotonic()
    wait_for(lambda: rig.arm.holding, "the bridge to report holding", timeout_s=5)
    held_after_s = time.monotonic() - killed
    # the last command arrived before the kill, so the watchdog must hold within its timeout of it
    assert held_after_s < rig.command_timeout_s + 0.5, f"the bridge held {held_after_s:.2f} s after the kill"
    # the hold begins while the arm moves (~0.06 rad a tick): it comes to rest within ~6 ticks, as after an e-stop
    assert_holds(rig.arm, settle_ticks=6)
    stats = rig.arm.control("stats")
    assert stats["holding"] and not stats["estopped"]
    assert stats["watchdog_holds"] == before["watchdog_holds"] + 1
    _, source = new_source(before, stats)
    assert (source["missing"], source["out_of_order"], source["first_seq"]) == (0, 0, 1)
    assert source["last_seq"] == source["received"]
    run.kill()
    assert run.proc.returncode == -9


def test_an_estop_from_a_third_process_stops_the_arm_and_the_runtime_at_once(rig, bundle):
    run, before = start_moving(rig, bundle)
    exit_seen: list[float] = []  # when the runtime's process ended, noted while the test watches the arm

    def note_exit() -> None:
        run.proc.wait(WAIT_S)
        exit_seen.append(time.monotonic())

    waiter = threading.Thread(target=note_exit, daemon=True)
    waiter.start()
    tool = subprocess.Popen([sys.executable, "-m", "hypergoal.drivers.estop", "--robot", str(rig.config)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        wait_for(lambda: rig.arm.arm_estopped, "the bridge to report the e-stop")
        estopped, at_estop = time.monotonic(), joints(rig.arm)
        # the arm brakes to rest within ~6 ticks (it moved ~0.06 rad a tick), then holds, while the runtime goes away
        held = assert_holds(rig.arm, settle_ticks=6)
        waiter.join(10)  # the runtime's --max-steps would let it run 30 s
        assert exit_seen, "hypergoal-run kept running after the e-stop"
        summary = run.summary()
        assert tool.wait(WAIT_S) == 0 and "is e-stopped" in tool.stdout.read()
    finally:
        run.kill()
        if tool.poll() is None:
            tool.kill()
    excursion = np.abs(held - at_estop).max()  # where the e-stop found it, less than a tick's motion away
    assert excursion < 0.05, f"the arm went on {excursion:.3f} rad after the e-stop"
    assert exit_seen[0] - estopped < 1.0, f"hypergoal-run took {exit_seen[0] - estopped:.2f} s to stop"
    assert run.proc.returncode == 4 and summary["result"] == "safety_stop" and "e-stop" in summary["reason"]
    stats = rig.arm.control("stats")
    assert stats["estopped"] and stats["holding"] and stats["estops"] == before["estops"] + 1
    assert rig.arm.arm_estopped and rig.arm.holding


# -- tests that start their own bridge ------------------------------------------------------------------------------
@pytest.mark.parametrize("transport", TRANSPORTS)
def test_killing_the_bridge_stops_the_runtime_with_exit_4_and_keeps_its_recording(tmp_path, bundle, transport):
    config = write_arm_config(tmp_path, transport, f"kill_{transport}")
    bridge = BridgeProcess(config, transport).start()
    rec = tmp_path / "rec"
    run = Runtime(config, bundle, "--max-steps", 600, "--record", rec)

    def rows() -> int:
        return len(read_steps(rec)["step"]) if (rec / "steps.csv").exists() else 0

    try:
        wait_for(lambda: rows() >= 10, "10 recorded steps", poll_s=0.02)
        bridge.kill()
        killed, rows_at_kill = time.monotonic(), rows()
        exited = run.wait_exit()
        summary = run.summary()
    finally:
        run.kill()
        bridge.kill()
    assert run.proc.returncode == 4, (summary, run.stderr)
    assert summary["result"] == "safety_stop" and "no fresh joint state" in summary["reason"]
    stopped_after_s = exited - killed
    timeouts_s = LOOP["obs_timeout_s"] + LOOP["stop_timeout_s"]
    assert LOOP["stop_timeout_s"] <= stopped_after_s < timeouts_s + SLACK_S, stopped_after_s
    # it held (stale ticks) for the stop timeout before stopping: about stop_timeout_s x rate ticks
    stale = summary["safety"]["stale_observation"]
    assert stale >= 0.5 * LOOP["stop_timeout_s"] * summary["rate_hz"]
    # the recording is intact: every fresh tick, consecutive from 0, frames and summary to match
    steps = read_steps(rec)
    n = len(steps["step"])
    assert n >= rows_at_kill and np.array_equal(steps["step"], np.arange(n))
    assert n == summary["steps"] - (stale - 1)  # the stale ticks (the last one stopped) are not recorded
    assert np.isfinite(np.stack(list(steps.values()))).all()
    assert (rec / "frames.u8").stat().st_size == n * FRAME_BYTES and (rec / "camera.mp4").stat().st_size > 0
    written = json.loads((rec / "summary.json").read_text())
    assert (written["recorded_steps"], written["dropped_steps"], written["exit_code"]) == (n, 0, 4)


def _listen_once(port: int, timeout_s: float = WAIT_S) -> None:
    """Accept one TCP connection on ``port`` and reset it: proof that a client is already trying to reach the arm
    there. The reset (SO_LINGER 0) leaves no TIME_WAIT behind, so the bridge can listen on the port next."""
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", port))
        listener.listen(1)
        listener.settimeout(timeout_s)
        conn, _ = listener.accept()
        conn.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        conn.close()


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_runtime_started_before_the_bridge_waits_then_runs_without_losing_commands(tmp_path, bundle, transport):
    config = write_arm_config(tmp_path, transport, f"early_{transport}")
    arm_config = load_arm_config(config)
    port = int(arm_config.zenoh.endpoint.rsplit(":", 1)[1]) if transport == "zenoh" else arm_config.can.port
    bridge = BridgeProcess(config, transport)
    run = Runtime(config, bundle, "--max-steps", 30)
    try:
        _listen_once(port)  # the runtime is up and looking for the arm (Zenoh connect / socketcand probe)
        assert run.proc.poll() is None
        bridge.start()
        summary = run.summary()
        assert run.proc.returncode == 3, (summary, run.stderr, bridge.log())
        assert summary["steps"] == summary["commands_sent"] == 30
        arm = observe(config, bridge)
        try:
            empty = {"sources": {}, "seq_missing": 0, "out_of_order": 0}
            assert_every_command_arrived_in_order(arm, empty, 30)
        finally:
            arm.close()
    finally:
        run.kill()
        bridge.stop()
