"""The camera health monitor (hypergoal-run --camera-check) on real simulator frames and a real shipped bundle.

The frames are those a real hypergoal-run process saw on the in-process simulator while reaching the shipped
pick_place bundle's example goal (its --record folder); the same run shows that warn mode on a clean camera warns
about nothing. A dark (0.3x), overexposed (2.5x), blurred (Gaussian sigma 3 px) and frozen camera, made from those
frames by hypergoal-bridge's own --camera-fault functions, each start the right condition; the `standard`
perturbation level (brightness +-15 %, pixel noise sigma 4) at both ends of its gain starts none over 200 ticks with
every tick checked. Over Zenoh, hypergoal-bridge --camera-fault frozen and a real hypergoal-run --camera-check
strict: exit 4 with one sentence, and the arm holds. The manifest section is validated, written by the exporter
from held-out frames (widened by the checkpoint's augmentation) and added by the upgrade tool.
"""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hypergoal.config import load_runtime_settings
from hypergoal.drivers.arm import ArmError
from hypergoal.manifest import BundleError, read_manifest
from hypergoal.perturbations import PhotometricDraw, degrade, load_level
from hypergoal.runtime.camera_health import CameraHealth
from hypergoal.runtime.goal import default_bundle
from hypergoal.sim_bridge.bridge import CAMERA_FAULTS
from tests.bridge_fixtures import BridgeProcess, wait_states, write_arm_config
from tests.bundle_edit import edit_manifest

ROOT = Path(__file__).resolve().parents[1]
GOAL = ROOT / "examples" / "pick_place" / "goal.png"
SHIPPED = default_bundle("pick_place")
SETTINGS = load_runtime_settings().camera_check
RATE_HZ = 20.0
#: the thresholds as shipped, but every tick checked: 200 checks in 200 ticks instead of about 14
EVERY_TICK = replace(SETTINGS, period_s=1.0 / RATE_HZ / 2)
RUN = [sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(GOAL), "--json"]
#: the bridge's start (MuJoCo scene, Zenoh with TLS) on this busy 2-core machine; never reached when things work
BRIDGE_START_S = 120.0


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    """hypergoal-run on the in-process simulator to the example goal, warn mode, its frames recorded."""
    folder = tmp_path_factory.mktemp("camera_run")
    proc = subprocess.run([*RUN, "--fast", "--camera-check", "warn", "--record", str(folder / "rec")],
                          capture_output=True, text=True, timeout=600)
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    frames = np.fromfile(folder / "rec" / "frames.u8", np.uint8).reshape(-1, 128, 128, 3)
    return proc, summary, frames


@pytest.fixture(scope="module")
def stats():
    camera = read_manifest(SHIPPED).doc.camera
    assert camera is not None, f"{SHIPPED} has no camera statistics (python -m hypergoal.export.upgrade)"
    return camera


def _feed(stats, frames: list[np.ndarray], mode: str = "warn", settings=EVERY_TICK) -> tuple[CameraHealth, list]:
    """Each frame as one tick with a new stamp; returns the monitor and the strict stop sentences it gave."""
    monitor = CameraHealth(stats, mode, RATE_HZ, settings, (128, 128, 3))
    stops = []
    for step, frame in enumerate(frames):
        problem = monitor.observe(step, frame, 1_000_000 * (step + 1))
        if problem:
            stops.append(problem)
    return monitor, stops


def _ticks(frames: np.ndarray, n: int = 200) -> list[np.ndarray]:
    """``n`` ticks of the run's frames, back and forth through them (a real sequence, never two equal neighbours)."""
    order = np.r_[np.arange(len(frames)), np.arange(len(frames) - 2, 0, -1)]
    return [frames[order[k % len(order)]] for k in range(n)]


def test_warn_mode_reaches_the_goal_on_a_clean_camera_without_a_warning(clean_run):
    proc, summary, frames = clean_run
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert summary["result"] == "goal" and summary["env_success"] is True
    camera = summary["camera"]
    assert camera["mode"] == "warn" and camera["statistics"] is True
    assert camera["warnings"] == {"dark": 0, "overexposed": 0, "blurred": 0, "frozen": 0}
    assert camera["active"] == []
    # the first 5 ticks, then one a second (20 ticks at 20 Hz) after the last of those; a tick that held for want
    # of a fresh observation (the first, on a busy machine) shows the monitor no frame
    steps, first = summary["steps"], SETTINGS.first_ticks
    expected = first + len(range(first - 1 + 20, steps, 20))
    assert expected - summary["safety"]["stale_observation"] <= camera["checks"] <= expected
    assert "camera check:" not in proc.stderr
    assert "camera check (warn): no warnings" in proc.stderr
    assert len(frames) >= steps - 1 >= 100  # the recorder's frames: the ticks that ran the policy


@pytest.mark.parametrize("fault,condition,words", [
    ("dark", "dark", "too dark: its"), ("overexposed", "overexposed", "overexposed: "),
    ("blur", "blurred", "blurred: its sharpness"), ("frozen", "frozen", "frozen: ")])
def test_each_camera_fault_starts_its_condition(clean_run, stats, fault, condition, words):
    frames = clean_run[2]
    if fault == "frozen":
        ticks = [frames[40].copy() for _ in range(200)]  # new frames, the same bytes
    else:
        ticks = [CAMERA_FAULTS[fault](f) for f in _ticks(frames)]
    monitor, _ = _feed(stats, ticks)
    assert {k for k, n in monitor.counts.items() if n} == {condition}
    assert monitor.counts[condition] == 1 and monitor.active == {condition}
    _, stops = _feed(stats, ticks, mode="strict")
    assert stops and words in stops[0], stops[:1]
    if fault != "frozen":  # the measured value against the accepted range, in the sentence
        assert " allowed (the training frames' accepted " in stops[0]


def test_the_sentence_gives_the_measured_value_against_the_range(clean_run, stats):
    dark = CAMERA_FAULTS["dark"](clean_run[2][0])
    _, stops = _feed(stats, [dark], mode="strict")
    measured = dark.reshape(-1, 3).mean(axis=0)
    low = np.array(stats.accepted.channel_mean.low) * (1 - SETTINGS.brightness_tolerance)
    k = int(np.argmax(low - measured))
    assert f"mean {measured[k]:.1f} is below the {low[k]:.1f} allowed" in stops[0]


def test_a_frozen_camera_is_caught_after_its_frame_count_and_clears_when_frames_move(clean_run, stats):
    frames = clean_run[2]
    monitor = CameraHealth(stats, "warn", RATE_HZ, SETTINGS, (128, 128, 3))
    n = monitor.frozen_frames
    assert n == max(SETTINGS.frozen_frames_min, int(np.ceil(SETTINGS.frozen_s * RATE_HZ)),
                    stats.frame_change.identical_run_max_frames + 1)
    for step in range(n - 1):
        monitor.observe(step, frames[10].copy(), step + 1)
    assert "frozen" not in monitor.active
    monitor.observe(n - 1, frames[10].copy(), n)
    assert monitor.active == {"frozen"}
    monitor.observe(n, frames[11], n + 1)
    assert monitor.active == set() and monitor.counts["frozen"] == 1
    # the same frame read again on the next tick (one stamp) is not a new frame: a slower camera is not frozen
    for step in range(3 * n):
        monitor.observe(n + 1 + step, frames[12], 10_000)
    assert monitor.active == set()


def test_a_frozen_camera_is_not_confused_with_changes_outside_the_sampled_rows(clean_run, stats):
    base = clean_run[2][30]
    monitor = CameraHealth(stats, "warn", RATE_HZ, SETTINGS, (128, 128, 3))
    sampled = {start // (128 * 3) for start, _ in monitor._rows}
    row = next(r for r in range(128) if r not in sampled)
    for step in range(3 * monitor.frozen_frames):
        frame = base.copy()
        frame[row, step % 128, 0] ^= 0xFF  # a different pixel each tick, in a row the per-frame hash skips
        monitor.observe(step, frame, step + 1)
    assert monitor.counts["frozen"] == 0


@pytest.mark.parametrize("gain", [0.85, 1.15])
def test_the_standard_perturbation_raises_no_alarm_over_200_ticks(clean_run, stats, gain):
    level = load_level("standard")
    assert level.brightness == pytest.approx(0.15) and level.pixel_noise_std == pytest.approx(4.0)
    rng = np.random.default_rng(7)
    draw = PhotometricDraw(gain=gain)  # the level's gain at its end, the noise drawn each frame
    ticks = [degrade(f, level, draw, rng) for f in _ticks(clean_run[2])]
    monitor, _ = _feed(stats, ticks)
    assert monitor.checks == 200
    assert monitor.counts == {"dark": 0, "overexposed": 0, "blurred": 0, "frozen": 0}


def test_clean_frames_raise_no_alarm_over_200_ticks(clean_run, stats):
    monitor, _ = _feed(stats, _ticks(clean_run[2]))
    assert monitor.checks == 200 and not any(monitor.counts.values())


def test_a_bundle_without_statistics_checks_frozen_frames_only_and_says_so_once(clean_run, caplog):
    frames = clean_run[2]
    with caplog.at_level(logging.WARNING, logger="hypergoal.runtime"):
        monitor, _ = _feed(None, [CAMERA_FAULTS["dark"](f) for f in _ticks(frames, 50)])
        assert not any(monitor.counts.values()) and monitor.checks == 0
        _feed(None, [frames[0].copy() for _ in range(50)])
    said = [r.getMessage() for r in caplog.records if "no camera statistics" in r.getMessage()]
    assert len(said) == 2  # once per monitor, i.e. once per run
    monitor, _ = _feed(None, [frames[0].copy() for _ in range(50)])
    assert monitor.counts["frozen"] == 1


# -- the manifest section ------------------------------------------------------------------------------------------
def test_every_shipped_bundle_carries_camera_statistics_of_its_task():
    import yaml

    index = yaml.safe_load((ROOT / "models" / "index.yaml").read_text())
    for task, variants in index.items():
        for folder in variants.values():
            manifest = read_manifest(ROOT / "models" / folder)
            camera = manifest.doc.camera
            assert camera is not None, folder
            # rendered for the bundle (the source names the task), or the held-out demos of its training data
            # (bundles exported before the source named their tasks: the manifest's training tasks say it)
            of_task = task in camera.source or ("held-out validation demos" in camera.source
                                                and task in manifest.raw["training"]["tasks"])
            assert of_task and camera.frames >= 400, folder
            assert min(camera.seen.channel_std.low) > 0 and camera.seen.sharpness.low > 0


@pytest.mark.parametrize("path,value,phrase", [
    (("camera", "seen", "channel_std", "low"), [0.0, 30.0, 30.0], "must have a positive low in every channel"),
    (("camera", "accepted", "sharpness", "low"), float("nan"), "must be a finite number"),
    (("camera", "frames"), 1, "must be at least 2"),
    (("camera", "seen", "channel_mean", "high"), [300.0, 200.0, 200.0], "must lie within 0-255"),
])
def test_a_bad_camera_section_is_refused_in_one_sentence(tmp_path, path, value, phrase):
    copy = tmp_path / "bundle"
    shutil.copytree(SHIPPED, copy)

    def change(raw):
        node = raw
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    edit_manifest(copy, change)
    with pytest.raises(BundleError, match=phrase) as err:
        read_manifest(copy)
    assert "\n" not in str(err.value)


def test_the_exporter_records_the_statistics_widened_by_the_checkpoints_augmentation(tmp_path):
    import torch

    from hypergoal.export.bundle import export_bundle
    from tests.export_fixtures import make_checkpoint
    from tests.train_fixtures import write_demos

    demos = write_demos(tmp_path / "demos.hdf5", demos=8, frames=20)
    ckpt = make_checkpoint(tmp_path / "gcbc.pt", "gcbc", demos, seed=5)
    raw = torch.load(ckpt, weights_only=False)
    raw["config"] = {**raw["config"], "augment_brightness": 0.2, "augment_pixel_noise_std": 4.0}
    torch.save(raw, ckpt)
    export_bundle(ckpt, tmp_path / "b", epsilon=1e-6, log=lambda *_: None)
    camera = read_manifest(tmp_path / "b").doc.camera
    assert camera is not None and camera.frames >= 20 and "held-out validation demos" in camera.source
    assert (camera.height_px, camera.width_px) == (64, 64)
    assert camera.augmentation.brightness == pytest.approx(0.2)
    assert camera.augmentation.pixel_noise_std == pytest.approx(4.0)
    assert np.allclose(camera.accepted.channel_mean.low, np.array(camera.seen.channel_mean.low) * 0.8)
    assert np.allclose(camera.accepted.channel_mean.high,
                       np.minimum(np.array(camera.seen.channel_mean.high) * 1.2, 255))
    assert camera.accepted.sharpness.low == pytest.approx(camera.seen.sharpness.low)  # the gain leaves it alone


# -- strict mode over Zenoh ----------------------------------------------------------------------------------------
class FaultyBridge(BridgeProcess):
    """hypergoal-bridge on the example goal's scene with --camera-fault."""

    def __init__(self, config: Path, fault: str):
        super().__init__(config, "zenoh")
        self.fault = fault

    def start(self) -> FaultyBridge:
        import os

        env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
        with open(self.log_path, "ab") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", "zenoh",
                                          "--config", str(self.config), "--scene", str(GOAL.with_suffix(".json")),
                                          "--camera-fault", self.fault], stdout=log, stderr=subprocess.STDOUT,
                                         env=env)
        return self


def test_strict_mode_on_a_frozen_camera_holds_the_arm_and_exits_4(tmp_path):
    from hypergoal.drivers.registry import open_arm

    # longer query and ready timeouts than shipped: on this busy machine the bridge may answer ctl/info late
    config = write_arm_config(tmp_path, "zenoh", "camera_frozen", query_timeout_s=10.0, ready_timeout_s=60.0)
    bridge = FaultyBridge(config, "frozen").start()
    watcher = None
    try:
        watcher = open_arm(config)
        watcher.take_lease = False  # only watches: the runtime under test takes the command lease
        watcher.connect()
        try:
            watcher.wait_ready(BRIDGE_START_S)
        except ArmError:
            pytest.fail(f"the bridge did not become ready; its log:\n{bridge.log()}")
        for _attempt in range(3):  # a machine stall that starves the bridge for 1 s ends a run as stale: again
            proc = subprocess.run([*RUN, "--robot", str(config), "--camera-check", "strict"], capture_output=True,
                                  text=True, timeout=300)
            assert proc.returncode == 4, (proc.returncode, proc.stderr[-2000:], bridge.log()[-2000:])
            summary = json.loads(proc.stdout.strip().splitlines()[-1])
            if not summary["reason"].startswith("no fresh joint state and camera frame"):
                break
        assert summary["result"] == "safety_stop" and summary["camera"]["warnings"]["frozen"] == 1, summary["reason"]
        reason = summary["reason"]
        assert reason.startswith("camera check (strict): the camera is frozen: ") and "the arm holds" in reason
        assert reason.count(". ") == 0 and "\n" not in reason
        assert "Traceback" not in proc.stderr
        # stopped once the frozen-frame count was reached (ticks that read a frame again do not count)
        frozen_frames = CameraHealth(read_manifest(SHIPPED).doc.camera, "strict", RATE_HZ, SETTINGS,
                                     (128, 128, 3)).frozen_frames
        assert f"{frozen_frames} new frames in a row" in reason
        assert summary["steps"] >= frozen_frames - 1
        wait_states(watcher, 3)
        held = np.array(watcher.read_state().joint_pos_rad)
        wait_states(watcher, 10)
        drift = np.abs(np.array(watcher.read_state().joint_pos_rad) - held).max()
        assert drift < 0.005, f"the joints moved {drift:.4f} rad after the camera stop"
    finally:
        if watcher is not None:
            watcher.close()
        bridge.stop()
    assert "--camera-fault frozen" in bridge.log()


def test_upgrade_refuses_frames_of_another_task(tmp_path):
    import h5py

    copy = tmp_path / "bundle"
    shutil.copytree(SHIPPED, copy)
    demos = tmp_path / "stack.hdf5"
    with h5py.File(demos, "w") as f:  # the collector's layout, just enough of it to be read
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps({"env_kwargs": {"task": "stack", "difficulty": "d0"}})
        data.create_dataset("demo_0/obs/agentview_image", data=np.zeros((4, 128, 128, 3), np.uint8))
    proc = subprocess.run([sys.executable, "-m", "hypergoal.export.upgrade", str(copy), "--camera-frames",
                           str(demos)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        f"error: {demos} holds demos of 'stack', not of the bundle's task 'pick_place'; collect frames of pick_place "
        f"with hypergoal-collect --task pick_place.")
    assert (copy / "manifest.yaml").read_bytes() == (SHIPPED / "manifest.yaml").read_bytes()


def test_repeated_frames_of_a_still_arm_are_not_a_frozen_camera_but_of_a_moving_arm_are(clean_run, stats):
    """The simulator renders a still scene byte for byte; repeats count as frozen only while a measured joint moves
    more than ``frozen_motion_rad`` since they began."""
    frame = clean_run[2][10]
    still = CameraHealth(stats, "warn", RATE_HZ, SETTINGS, (128, 128, 3))
    home = np.zeros(7)
    for step in range(5 * still.frozen_frames):
        still.observe(step, frame.copy(), step + 1, home + 0.5 * SETTINGS.frozen_motion_rad * (step % 2))
    assert still.counts["frozen"] == 0 and not still.active
    # the arm starts to move while the frames still repeat: frozen as soon as the motion exceeds the bound
    moving = 2.0 * SETTINGS.frozen_motion_rad
    still.observe(5 * still.frozen_frames, frame.copy(), 10 ** 6, home + moving)
    assert still.active == {"frozen"}
