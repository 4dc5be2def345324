"""The torch-free runtime: Policy against a torch reference, theta once per goal for G, the safety filter, the
control loop's stale-observation stop, hypergoal-run end to end on the in-process sim, and bad input."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from hypergoal.drivers.arm import SentCommand
from hypergoal.export.bundle import export_bundle
from hypergoal.manifest import BundleError, read_manifest
from tests.bundle_edit import edit_manifest, force_epsilon
from hypergoal.robot import load_robot
from hypergoal.runtime.loop import ControlLoop, LoopConfig
from hypergoal.runtime.policy import GoalImageError, Policy
from hypergoal.runtime.recorder import Recorder, read_steps
from hypergoal.runtime.safety import SafetyFilter
from hypergoal.sim_bridge.sim_driver import InProcessSimArm
from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.evaluation.rollout import TorchAgent
from tests.export_fixtures import make_checkpoint

QUIET = dict(log=lambda *_: None)
ROBOT = load_robot("panda")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """variant -> (checkpoint, bundle) of small untrained models that take the sim's 128 px frames."""
    root = tmp_path_factory.mktemp("runtime_bundles")
    out = {}
    for variant in ("full", "goal", "gcbc", "hyperzero"):
        ckpt = make_checkpoint(root / f"{variant}.pt", variant, seed=3)
        export_bundle(ckpt, root / variant, epsilon=1e-6, **QUIET)  # no goal is ever "reached" by accident
        out[variant] = (ckpt, root / variant)
    return out


@pytest.fixture(scope="module")
def goal_png(tmp_path_factory):
    folder = tmp_path_factory.mktemp("goal")
    subprocess.run([sys.executable, "-m", "hypergoal.sim_bridge.cli", "goal", "--task", "reach", "--difficulty",
                    "d0", "--seed", "3", "--out", str(folder / "goal.png")], check=True, capture_output=True)
    return folder / "goal.png"


def _frames(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (n, 128, 128, 3), dtype=np.uint8), rng.normal(0, 0.3, (n, 8)).astype(np.float32)


@pytest.mark.parametrize("variant", ["full", "goal", "gcbc", "hyperzero"])
def test_policy_equals_the_torch_reference_step_by_step(tiny, variant):
    """Same goal, same frames: Policy (onnxruntime + numpy, chunk 2 with temporal ensembling) == TorchAgent."""
    ckpt, bundle = tiny[variant]
    policy, agent = Policy.from_bundle(bundle), TorchAgent(load_checkpoint(ckpt))
    images, proprio = _frames(7)
    policy.set_goal(images[0])
    agent.reset(images[0])
    seen = []
    for image, s in zip(images[1:], proprio[1:]):
        out = policy.step(image, s[:7], float(s[7]))
        joints, _, distance = agent.act(SimpleNamespace(image=image, joint_pos_rad=s[:7], gripper=float(s[7])))
        np.testing.assert_allclose(out.joint_targets_rad, joints, atol=1e-4)
        assert out.goal_distance == pytest.approx(distance, abs=1e-4)
        seen.append(out.joint_targets_rad.copy())
    assert np.ptp(np.array(seen), axis=0).max() > 1e-3, "actions must vary with the frames for this to mean much"


def test_g_variant_computes_theta_once_per_goal_and_full_every_step(tiny):
    images, proprio = _frames(6, seed=1)
    g = Policy.from_bundle(tiny["goal"][1])
    g.set_goal(images[0])
    theta = g._theta.copy()
    for image, s in zip(images[1:], proprio[1:]):
        g.step(image, s[:7], float(s[7]))
    assert g.theta_computations == 1 and np.array_equal(g._theta, theta)
    g.set_goal(images[1])
    assert g.theta_computations == 2 and not np.array_equal(g._theta, theta)
    full = Policy.from_bundle(tiny["full"][1])
    full.set_goal(images[0])
    for image, s in zip(images[1:], proprio[1:]):
        full.step(image, s[:7], float(s[7]))
    assert full.theta_computations == 5


def test_step_before_set_goal_and_wrong_frames_are_refused(tiny):
    policy = Policy.from_bundle(tiny["full"][1])
    with pytest.raises(RuntimeError, match="set_goal"):
        policy.step(np.zeros((128, 128, 3), np.uint8), np.zeros(7), 1.0)
    with pytest.raises(GoalImageError, match="rejected, not resized"):
        policy.set_goal(np.zeros((64, 64, 3), np.uint8))


# -- safety filter -------------------------------------------------------------------------------------------------

def _filter():
    return SafetyFilter.for_robot(ROBOT, 20.0, max_step_fraction=1.0, joint_limit_margin_rad=0.02)


def test_safety_filter_limits_the_step_per_tick_and_the_joint_range():
    f, out = _filter(), np.zeros(7)
    here = np.asarray(ROBOT.home_rad, float)
    g = f.filter(here + 1.0, 0.5, here, 0.5, out)
    np.testing.assert_allclose(out - here, ROBOT.joint_velocity_max_rad_s / 20.0)
    assert g == 0.5 and f.counts["max_step"] == 1
    near_top = np.asarray(ROBOT.joint_upper_rad) - 0.01
    f = _filter()  # each scenario from a fresh filter: it also bounds the step against its last command
    f.filter(near_top + 0.05, 0.5, near_top, 0.5, out)
    np.testing.assert_allclose(out, np.asarray(ROBOT.joint_upper_rad) - 0.02)
    assert f.counts["joint_limit"] == 1
    small = here + 0.01
    f = _filter()
    assert f.filter(small, 0.3, here, 0.5, out) == 0.3
    np.testing.assert_allclose(out, small)


def test_safety_filter_clips_the_gripper_and_holds_on_non_finite_output():
    f, out = _filter(), np.zeros(7)
    here = np.asarray(ROBOT.home_rad, float)
    assert f.filter(here, 1.7, here, 0.4, out) == 1.0 and f.counts["gripper_range"] == 1
    assert f.filter(here, -0.2, here, 0.4, out) == 0.0
    for bad_targets, bad_gripper in ((np.full(7, np.nan), 0.5), (here, np.inf), (here + np.array([0, 0, np.inf, 0, 0, 0, 0]), 0.5)):
        g = f.filter(bad_targets, bad_gripper, here, 0.4, out)
        np.testing.assert_allclose(out, here)
        assert g == 0.4
    assert f.counts["non_finite"] == 3


# -- control loop ----------------------------------------------------------------------------------------------------

class _ConnectionLost(InProcessSimArm):
    """The in-process sim whose state and frames stop arriving after ``alive_sends`` commands — what the runtime
    sees when a transport dies (the cross-process version, a killed bridge, is in the drivers' HIL tests); the
    commands after that are not written, as a driver reports them (``SentCommand.written`` False)."""

    def __init__(self, alive_sends, **kw):
        super().__init__("reach", "d0", 0, **kw)
        self.alive_sends, self.sent = alive_sends, []

    def send(self, joint_targets_rad, gripper):
        self.sent.append((np.array(joint_targets_rad), gripper))
        if len(self.sent) <= self.alive_sends:
            return super().send(joint_targets_rad, gripper)
        return SentCommand(np.array(joint_targets_rad), gripper, len(self.sent), written=False)


def test_stale_observation_holds_then_stops_with_exit_4(tiny):
    policy = Policy.from_bundle(tiny["full"][1])
    policy.set_goal(np.zeros((128, 128, 3), np.uint8))
    cfg = LoopConfig.load(policy, rate_hz=50.0, max_steps=500)
    cfg = LoopConfig(**{**cfg.__dict__, "obs_timeout_s": 0.1, "stop_timeout_s": 0.3, "epsilon": None})
    with _ConnectionLost(5, realtime=True) as arm:
        start = time.monotonic()
        result = ControlLoop(arm, policy, cfg).run()
        elapsed = time.monotonic() - start
        last_state = arm.read_state()
    assert result.result == "safety_stop" and result.exit_code == 4 and "no fresh joint state" in result.reason
    assert 0.4 <= elapsed < 2.0  # 5 live ticks + 0.1 s until stale + 0.3 s stale
    # until the last state is 0.1 s old the loop cannot know and keeps acting; from then on it only holds
    hold = np.clip(last_state.joint_pos_rad, ROBOT.joint_lower_rad + 0.02, ROBOT.joint_upper_rad - 0.02)
    is_hold = [np.allclose(targets, hold) for targets, _ in arm.sent[5:]]
    first = is_hold.index(True)
    assert all(is_hold[first:]) and len(is_hold) - first >= 10  # 0.3 s of holds at 50 Hz, minus scheduling slack
    assert first <= 7  # 0.1 s at 50 Hz = 5 ticks until stale, plus slack
    assert result.safety_counts["stale_observation"] == len(is_hold) - first
    assert result.commands_sent == 5  # the commands of the dead link are not counted as sent


def test_loop_paces_a_realtime_arm_to_the_rate_and_drives_a_lockstep_one_freely(tiny):
    policy = Policy.from_bundle(tiny["goal"][1])
    policy.set_goal(np.zeros((128, 128, 3), np.uint8))
    for rate_hz, realtime in ((50.0, True), (100.0, False)):
        cfg = LoopConfig.load(policy, rate_hz=rate_hz, max_steps=20)
        with InProcessSimArm("reach", "d0", 0, realtime=realtime, control_hz=rate_hz) as arm:
            start = time.monotonic()
            result = ControlLoop(arm, policy, cfg).run()
            elapsed = time.monotonic() - start
            sim_time_s = arm.sim.data.time
        assert result.result == "timeout" and result.steps == 20
        assert sim_time_s == pytest.approx(20 / rate_hz, abs=1e-6)  # the sim's control period follows the rate
        if realtime:
            assert elapsed >= 19 / rate_hz  # never faster than the rate (a lower bound: no timing assert)
        else:
            assert not result.lateness_ms.any()  # lockstep: no deadlines to be late for


class _BadReadings(InProcessSimArm):
    """The sim whose joint state turns NaN (or whose frames change size) after a few ticks: a faulty encoder or
    camera. The loop must hold the last good position and stop, never pass the readings on."""

    def __init__(self, fault, **kw):
        super().__init__("reach", "d0", 0, **kw)
        self.fault, self.sent = fault, []

    def read_state(self):
        state = super().read_state()
        if len(self.sent) >= 4 and self.fault == "nan":
            return replace(state, joint_pos_rad=np.full(7, np.nan))
        return state

    def read_image(self):
        frame = super().read_image()
        if len(self.sent) >= 4 and self.fault == "frame":
            return replace(frame, image=np.zeros((64, 64, 3), np.uint8))
        return frame

    def send(self, joint_targets_rad, gripper):
        self.sent.append(np.array(joint_targets_rad))
        return super().send(joint_targets_rad, gripper)


@pytest.mark.parametrize("fault", ["nan", "frame"])
def test_implausible_readings_hold_the_last_good_position_then_stop(tiny, fault):
    policy = Policy.from_bundle(tiny["full"][1])
    policy.set_goal(np.zeros((128, 128, 3), np.uint8))
    cfg = LoopConfig.load(policy, rate_hz=50.0, max_steps=500)
    cfg = LoopConfig(**{**cfg.__dict__, "stop_timeout_s": 0.2})
    with _BadReadings(fault, realtime=True) as arm:
        result = ControlLoop(arm, policy, cfg).run()
    assert result.result == "safety_stop" and result.steps < 30
    assert all(np.all(np.isfinite(t)) for t in arm.sent)
    good = arm.sent[4:]
    assert len(good) >= 5 and all(np.allclose(t, good[0]) for t in good)  # one hold position, repeated


def test_estop_stops_the_loop_at_once(tiny):
    policy = Policy.from_bundle(tiny["goal"][1])
    policy.set_goal(np.zeros((128, 128, 3), np.uint8))
    cfg = LoopConfig.load(policy, max_steps=50)
    with InProcessSimArm("reach", "d0", 0, realtime=False) as arm:
        arm.estop()
        result = ControlLoop(arm, policy, cfg).run()
    assert result.result == "safety_stop" and result.steps == 0 and "e-stop" in result.reason


def test_recorder_keeps_every_step_and_writes_plot_and_video(tmp_path):
    rec = Recorder(tmp_path / "r", (128, 128, 3), list(ROBOT.joint_names), epsilon=1.0, control_hz=20.0)
    for k in range(30):
        image = np.full((128, 128, 3), k * 8, np.uint8)
        rec.record(k, k / 20, np.full(7, k * 0.01), 0.5, np.full(7, k * 0.02), 0.4, np.full(7, 0.1), 0.3,
                   3.0 - 0.1 * k, 1.5, 0.1, 0, image)
    rec.close({"result": "goal"})
    steps = read_steps(tmp_path / "r")
    np.testing.assert_allclose(steps["step"], np.arange(30))
    np.testing.assert_allclose(steps["goal_distance"], 3.0 - 0.1 * np.arange(30), atol=1e-5)
    np.testing.assert_allclose(steps["target_rad_joint3"], np.arange(30) * 0.02, atol=1e-6)
    frames = np.fromfile(tmp_path / "r" / "frames.u8", np.uint8).reshape(30, 128, 128, 3)
    assert frames[17].mean() == 17 * 8
    assert cv2.imread(str(tmp_path / "r" / "goal_distance.png")).shape == (360, 720, 3)
    video = cv2.VideoCapture(str(tmp_path / "r" / "camera.mp4"))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == 30
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["recorded_steps"] == 30


# -- hypergoal-run end to end -----------------------------------------------------------------------------------------

def _run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def test_run_on_the_embedded_sim_times_out_with_exit_3_and_records(tiny, goal_png, tmp_path):
    proc = _run("--goal", goal_png, "--bundle", tiny["full"][1], "--max-steps", 12, "--fast",
                "--record", tmp_path / "rec", "--json")
    assert proc.returncode == 3, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["result"] == "timeout" and summary["steps"] == 12 and summary["env_success"] is False
    assert summary["step_ms_median"] > 0 and summary["missed_ticks"] == 0 and summary["first_command_s"] > 0
    steps = read_steps(tmp_path / "rec")
    assert len(steps["step"]) == 12
    # every command that went out is the filtered one: within one max step of the measured joints
    limit = np.asarray(ROBOT.joint_velocity_max_rad_s) * 1.5 / 20 + 1e-6
    for j, name in enumerate(ROBOT.joint_names):
        assert np.all(np.abs(steps[f"target_rad_{name}"] - steps[f"joint_pos_rad_{name}"]) <= limit[j])
    assert (tmp_path / "rec" / "camera.mp4").stat().st_size > 0


def test_goal_is_reached_after_the_distance_stays_below_epsilon_for_hold_ticks(tiny, goal_png, tmp_path):
    copy = _copy(tiny["goal"][1], tmp_path)
    force_epsilon(copy, 1e9, hold_ticks=4)  # every tick is below: done after exactly 4 ticks
    proc = _run("--goal", goal_png, "--bundle", copy, "--fast", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["result"] == "goal" and summary["auto_success"] and summary["steps"] == 4


def test_ctrl_c_holds_and_exits_130_with_the_recording_intact(tiny, goal_png, tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal_png), "--bundle",
                             str(tiny["goal"][1]), "--record", str(tmp_path / "rec"), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv = tmp_path / "rec" / "steps.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not csv.exists() or csv.read_text().count("\n") < 6):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["result"] == "interrupted"
    assert len(read_steps(tmp_path / "rec")["step"]) == summary["steps"] >= 5


def test_a_killed_run_loses_at_most_the_last_step(tiny, goal_png, tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal_png), "--bundle",
                             str(tiny["full"][1]), "--record", str(tmp_path / "rec")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    csv = tmp_path / "rec" / "steps.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not csv.exists() or csv.read_text().count("\n") < 10):
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    steps = read_steps(tmp_path / "rec")
    n = len(steps["step"])
    assert n >= 9 and np.array_equal(steps["step"], np.arange(n))
    assert (tmp_path / "rec" / "frames.u8").stat().st_size >= (n - 1) * 128 * 128 * 3


# -- bad input: exit 1, one sentence, nothing moved -------------------------------------------------------------------

def _assert_bad(proc, phrase, record=None):
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and phrase in lines[0], proc.stderr
    if record is not None:
        assert not record.exists(), "nothing may start (or be recorded) after bad input"


def test_missing_and_unreadable_goal_files(tiny, tmp_path):
    _assert_bad(_run("--goal", tmp_path / "nope.png", "--bundle", tiny["full"][1]), "no goal image")
    (tmp_path / "bad.png").write_text("not an image")
    _assert_bad(_run("--goal", tmp_path / "bad.png", "--bundle", tiny["full"][1]), "not a readable image")


def test_wrong_goal_size_and_channels_are_rejected(tiny, goal_png, tmp_path):
    image = cv2.imread(str(goal_png))
    cv2.imwrite(str(tmp_path / "small.png"), cv2.resize(image, (64, 64)))
    _assert_bad(_run("--goal", tmp_path / "small.png", "--bundle", tiny["full"][1], "--record", tmp_path / "r"),
                "rejected, not resized", tmp_path / "r")
    cv2.imwrite(str(tmp_path / "grey.png"), cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    _assert_bad(_run("--goal", tmp_path / "grey.png", "--bundle", tiny["full"][1]), "1 channel")
    cv2.imwrite(str(tmp_path / "rgba.png"), cv2.cvtColor(image, cv2.COLOR_BGR2BGRA))
    _assert_bad(_run("--goal", tmp_path / "rgba.png", "--bundle", tiny["full"][1]), "4 channel")


def _copy(bundle, tmp_path):
    copy = tmp_path / "bundle"
    shutil.copytree(bundle, copy)
    return copy


def test_bundle_with_a_missing_file_or_changed_byte(tiny, goal_png, tmp_path):
    copy = _copy(tiny["full"][1], tmp_path)
    data = bytearray((copy / "encoder.onnx").read_bytes())
    data[100] ^= 0xFF
    (copy / "encoder.onnx").write_bytes(bytes(data))
    _assert_bad(_run("--goal", goal_png, "--bundle", copy, "--record", tmp_path / "r"), "does not match the sha256",
                tmp_path / "r")
    (copy / "encoder.onnx").unlink()
    _assert_bad(_run("--goal", goal_png, "--bundle", copy), "lacks encoder.onnx")


def test_bundle_of_another_format_version_or_another_arm(tiny, goal_png, tmp_path):
    copy = _copy(tiny["goal"][1], tmp_path)
    edit_manifest(copy, lambda m: {**m, "format_version": 99})
    _assert_bad(_run("--goal", goal_png, "--bundle", copy), "format version 99")
    edit_manifest(copy, lambda m: {**m, "format_version": 2})
    edit_manifest(copy, lambda m: m["robot"]["joint_names"].__setitem__(6, "wrist"))
    _assert_bad(_run("--goal", goal_png, "--bundle", copy), "the bundle drives the joints ['joint1', 'joint2', "
                "'joint3', 'joint4', 'joint5', 'joint6', 'wrist'] but the panda arm's robot description has")
    edit_manifest(copy, lambda m: m["robot"]["joint_names"].__setitem__(6, "joint7"))
    edit_manifest(copy, lambda m: m["robot"]["joint_upper_rad"].__setitem__(3, -0.5))
    _assert_bad(_run("--goal", goal_png, "--bundle", copy), "the bundle's 'joint4' range [-3.0718, -0.5000] rad is "
                "not the one the panda arm's robot description gives ([-3.0718, -0.0698] rad)")


def test_without_bundle_or_scene_the_message_says_what_to_pass(goal_png, tmp_path):
    shutil.copy(goal_png, tmp_path / "g.png")  # no goal.json next to it
    proc = _run("--goal", tmp_path / "g.png")
    _assert_bad(proc, "pass --bundle DIR")
    empty = tmp_path / "models"
    empty.mkdir()
    proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal_png)],
                          capture_output=True, text=True, env={**os.environ, "HYPERGOAL_MODELS": str(empty)})
    _assert_bad(proc, "no bundle ships for the task 'reach'")


def test_the_index_first_entry_is_the_default_and_variant_picks_another(tiny, goal_png, tmp_path):
    models = tmp_path / "models"
    for variant in ("gcbc", "goal"):
        shutil.copytree(tiny[variant][1], models / f"reach_{variant}")
    (models / "index.yaml").write_text("reach:\n  gcbc: reach_gcbc\n  goal: reach_goal\n")
    env = {**os.environ, "HYPERGOAL_MODELS": str(models)}
    ran = {}
    for extra in ([], ["--variant", "goal"]):
        proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal_png), "--fast",
                               "--max-steps", "3", "--json", *extra], capture_output=True, text=True, env=env)
        assert proc.returncode == 3, proc.stderr
        summary = json.loads(proc.stdout.strip().splitlines()[-1])
        ran[tuple(extra)] = (summary["variant"], Path(summary["bundle"]).name)
    assert ran == {(): ("gcbc", "reach_gcbc"), ("--variant", "goal"): ("goal", "reach_goal")}
    proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal_png), "--variant",
                           "full"], capture_output=True, text=True, env=env)
    _assert_bad(proc, "no full bundle ships for the task 'reach' (shipped for it: gcbc, goal)")
    report = tmp_path / "eval" / "report.json"
    for module, args in (("runtime.cli", ["--goal", str(goal_png)]),
                         ("evaluation.evaluate", ["--task", "reach", "--difficulty", "d0", "--out", str(report)])):
        proc = subprocess.run([sys.executable, "-m", f"hypergoal.{module}", *args, "--bundle",
                               str(models / "reach_gcbc"), "--variant", "goal"], capture_output=True, text=True, env=env)
        assert proc.returncode == 2 and "--variant goal asks for another model than the gcbc bundle" in proc.stderr
    assert not report.parent.exists()


def test_manifest_reader_refuses_a_foreign_file(tmp_path):
    (tmp_path / "manifest.yaml").write_text("format: something-else\n")
    with pytest.raises(BundleError, match="not a hypergoal bundle manifest"):
        read_manifest(tmp_path)


def test_the_packed_target_mlp_equals_the_one_on_theta_views():
    """The G-variant's per-step MLP ([W | b]^T packed once per goal) gives what the MLP on theta's views gives, and
    both the float64 reference; a new pack replaces the weights."""
    from hypergoal.runtime.target_mlp import TargetMLP
    from hypergoal.theta import ThetaLayout, mlp_forward

    layout = ThetaLayout((20, 32, 16, 6))
    rng = np.random.default_rng(4)
    mlp = TargetMLP(layout)
    for _ in range(2):
        theta = rng.normal(0, 0.3, layout.size).astype(np.float32)
        x = rng.normal(0, 1, 20).astype(np.float32)
        reference = mlp_forward(theta.astype(np.float64)[None], layout, x.astype(np.float64)[None])[0]
        mlp.pack(theta)
        np.testing.assert_allclose(mlp.packed(x), reference, atol=1e-5)
        np.testing.assert_allclose(mlp(theta, x), reference, atol=1e-5)
        assert np.ptp(reference) > 0.1
