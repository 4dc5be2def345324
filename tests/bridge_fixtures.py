"""Helpers for the driver and bridge tests: arm configs on free loopback ports, the bridge as a real process, and
waits that end on a condition (a handshake or a state the arm reports), never on a fixed sleep."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import yaml

from hypergoal.config import config_path

TRANSPORTS = ("zenoh", "can")
TASK = "reach"
WAIT_S = 20.0   # generous bound for conditions on this shared 2-core machine; never reached when things work


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_arm_config(folder: Path, transport: str, robot_id: str, **changes) -> Path:
    """A copy of the shipped config/robots/<transport>.yaml on free loopback ports, with ``changes`` applied."""
    raw = yaml.safe_load(config_path(f"robots/{transport}.yaml").read_text())
    raw["description"] = str(config_path("robots/panda.yaml"))
    raw["robot_id"] = robot_id
    raw["zenoh"]["endpoint"] = f"{raw['zenoh']['endpoint'].split('/')[0]}/127.0.0.1:{free_port()}"  # tls/ as shipped
    if transport == "can":
        raw["can"]["port"] = free_port()
    for key, value in changes.items():
        raw[key] = value if not isinstance(value, dict) else {**raw.get(key, {}), **value}
    path = folder / f"{transport}_{robot_id}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


class BridgeProcess:
    """``python -m hypergoal.sim_bridge.bridge`` on an arm config, its log in a file beside the config."""

    def __init__(self, config: Path, transport: str):
        self.config, self.transport = config, transport
        self.log_path = config.with_suffix(".log")
        self.proc: subprocess.Popen | None = None

    def start(self) -> BridgeProcess:
        env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
        with open(self.log_path, "ab") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport",
                                          self.transport, "--config", str(self.config), "--task", TASK],
                                         stdout=log, stderr=subprocess.STDOUT, env=env)
        return self

    def log(self) -> str:
        return self.log_path.read_text() if self.log_path.exists() else ""

    def kill(self) -> None:
        """SIGKILL: the bridge dies without closing anything, as in a crash."""
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def stop(self) -> int | None:
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                return self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.proc.returncode if self.proc else None


def wait_for(condition: Callable[[], bool], what: str, timeout_s: float = WAIT_S, poll_s: float = 0.005) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(poll_s)


def wait_states(arm, count: int) -> None:
    """Wait until ``count`` more joint states have arrived (the arm ticks at the control rate)."""
    start = arm.read_state().seq
    wait_for(lambda: (arm.read_state().seq - start) % 65536 >= count, f"{count} new states")


def ready_arm(bridge: BridgeProcess):
    """A connected client arm on ``bridge``, reset to reach d0 seed 0 and at home (generator for a fixture)."""
    from hypergoal.drivers.arm import ArmError
    from hypergoal.drivers.registry import open_arm

    arm = open_arm(bridge.config)
    arm.connect()
    try:
        arm.wait_ready(20)
    except ArmError:
        pytest.fail(f"bridge did not become ready; its log:\n{bridge.log()}")
    arm.reset_scene("reach", "d0", 0)
    wait_for(lambda: not arm.estopped and arm.read_state().joint_pos_rad[0] == pytest.approx(0, abs=1e-3),
             "the reset arm at home")
    yield arm
    arm.close()
