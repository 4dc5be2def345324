"""The Quickstart over two processes with nothing configured: after ``hypergoal-keys init`` (``$HYPERGOAL_KEYS``
names a fresh folder), ``hypergoal-bridge --transport zenoh --scene examples/pick_place/goal.json`` on the shipped
config/robots/zenoh.yaml (mutual TLS on its default endpoint) and ``hypergoal-run --goal examples/pick_place/goal.png
--robot zenoh`` reach the goal. Both start from an empty folder, as the installed console commands, so the example
goal and its scene come from the package. The default endpoint's port is shared with anything else on this
computer: the test waits for it to be free and skips, naming the port, when another process keeps it."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hypergoal.drivers.arm_config import load_arm_config
from tests.bridge_fixtures import WAIT_S, wait_for

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
SCENE = json.loads((ROOT / "examples" / "pick_place" / "goal.json").read_text())
#: how long the default endpoint's port may be held by another process before the test gives up on it [s]
PORT_WAIT_S = 60.0


def _default_endpoint() -> tuple[str, int]:
    endpoint = load_arm_config("zenoh").zenoh.endpoint  # tls/127.0.0.1:7447 as shipped
    host, port = endpoint.split("/", 1)[1].rsplit(":", 1)
    return host, int(port)


def _listening(host: str, port: int) -> bool:
    try:
        socket.create_connection((host, port), timeout=0.2).close()
        return True
    except OSError:
        return False


def _command(name: str, *args: str, cwd: Path, env: dict, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / name), *args], cwd=cwd, env=env, capture_output=True, text=True, **kwargs)


def test_the_quickstart_reaches_the_goal_with_default_configs_after_hypergoal_keys_init(tmp_path):
    host, port = _default_endpoint()
    deadline = time.monotonic() + PORT_WAIT_S
    while _listening(host, port):
        if time.monotonic() > deadline:
            pytest.skip(f"{host}:{port}, the shipped zenoh.yaml's endpoint, is held by another process")
        time.sleep(1.0)
    keys, work = tmp_path / "keys", tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "HYPERGOAL_KEYS": str(keys), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    init = _command("hypergoal-keys", "init", cwd=work, env=env, timeout=60)
    assert init.returncode == 0, init.stderr
    assert {"ca.pem", "arm.pem", "arm.key", "host.pem", "host.key"} <= {p.name for p in keys.iterdir()}

    log_path = tmp_path / "bridge.log"
    with open(log_path, "wb") as log:
        bridge = subprocess.Popen([str(BIN / "hypergoal-bridge"), "--transport", "zenoh", "--scene",
                                   "examples/pick_place/goal.json"], cwd=work, env=env, stdout=log,
                                  stderr=subprocess.STDOUT)
    try:
        wait_for(lambda: "serving" in log_path.read_text() or bridge.poll() is not None, "the bridge to serve",
                 timeout_s=3 * WAIT_S, poll_s=0.1)
        served = log_path.read_text()
        assert bridge.poll() is None, served
        # the scene the example goal was made in (goal.json), on the shipped endpoint with mutual TLS
        assert f"pick_place {SCENE['difficulty']} seed {SCENE['seed']}" in served and f"tls/{host}:{port}" in served
        run = _command("hypergoal-run", "--goal", "examples/pick_place/goal.png", "--robot", "zenoh", "--json",
                       cwd=work, env=env, timeout=300)
        assert run.returncode == 0, (run.stdout, run.stderr, log_path.read_text())
        summary = json.loads(run.stdout)
        assert summary["result"] == "goal" and summary["robot"] == "zenoh", summary
        assert summary["env_success"] is True, summary  # the simulator agrees: the cube is on its plate
        assert summary["commands_sent"] == summary["steps"] > 0
    finally:
        if bridge.poll() is None:
            bridge.send_signal(signal.SIGTERM)
        try:
            code = bridge.wait(20)
        except subprocess.TimeoutExpired:
            bridge.kill()
            code = bridge.wait(10)
    assert code == 0, log_path.read_text()


@pytest.mark.parametrize("args, code, phrase", [
    (["--scene", "examples/pick_place/goal.json", "--seed", "3"], 2,
     "--scene sets the task, difficulty and seed; drop --seed or --scene."),
    (["--scene", "nowhere/goal.png"], 1, "no goal.json at nowhere/goal.json; give the one hypergoal-sim goal wrote"),
])
def test_scene_refuses_a_clash_or_a_missing_file_in_one_sentence(tmp_path, args, code, phrase):
    proc = _command("hypergoal-bridge", "--transport", "zenoh", *args, cwd=tmp_path, env=dict(os.environ),
                    timeout=60)
    assert proc.returncode == code, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0] == f"error: {phrase}" or phrase in lines[0], proc.stderr


def test_scene_takes_a_bad_goal_json_as_one_sentence(tmp_path):
    (tmp_path / "goal.json").write_text(json.dumps({**SCENE, "seed": "abc"}))
    proc = _command("hypergoal-bridge", "--transport", "zenoh", "--scene", "goal.json", cwd=tmp_path,
                    env=dict(os.environ), timeout=60)
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1, proc.stderr
    assert "seed must be a whole number, got 'abc'" in proc.stderr and "Traceback" not in proc.stderr
