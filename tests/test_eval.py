"""hypergoal-eval: rollouts through the runtime's Policy and loop on the in-process sim, report and plots."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from hypergoal.export.bundle import export_bundle
from hypergoal.evaluation.evaluate import Rollout, evaluate, goal_stop_tick, scene_offsets_m, summarise
from hypergoal.runtime.loop import GoalCheck
from hypergoal.runtime.policy import Policy
from tests.bundle_edit import force_epsilon
from tests.export_fixtures import make_checkpoint

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    export_bundle(make_checkpoint(root / "m.pt", "goal"), root / "b", epsilon=1e-6, log=lambda *_: None)
    return root / "b"


def _eval(bundle, out, *extra):
    return subprocess.run([sys.executable, "-m", "hypergoal.evaluation.evaluate", "--bundle", str(bundle), "--task",
                           "reach", "--difficulty", "d0", "--episodes", "2", "--seed", "10000", "--max-steps", "6",
                           "--out", str(out), "--no-progress", "--json", *extra], capture_output=True, text=True)


def test_report_json_markdown_and_plots(bundle, tmp_path):
    proc = _eval(bundle, tmp_path / "r" / "report.json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    for key in ("success_rate", "auto_success_rate", "detection_accuracy", "detection_recall", "episodes"):
        assert key in report
    assert report["episodes"] == 2 and [r["seed"] for r in report["rollouts"]] == [10000, 10001]
    assert all(r["steps"] == 6 and not r["auto_success"] for r in report["rollouts"])  # epsilon ~0: never done
    assert report["auto_success_rate"] == 0.0
    for r in report["rollouts"]:  # 6 ticks from the reset: nowhere near the expert's final pose
        assert r["final_tcp_from_goal_m"] > 0.02 and r["final_keypoint_from_goal_m"] is not None
    assert report["success_ci95"][0] == 0.0 and report["success_ci95"][1] == pytest.approx(0.658, abs=1e-3)
    assert "| goal | reach | d0 | 2 | 0.00 (0.00-0.66) |" in (tmp_path / "r" / "report.md").read_text()
    for png in ("success.png", "goal_distance.png"):
        assert cv2.imread(str(tmp_path / "r" / png)) is not None


def test_goal_detection_counts_against_the_simulator(bundle, tmp_path):
    copy = tmp_path / "b"
    import shutil
    shutil.copytree(bundle, copy)
    force_epsilon(copy, 1e9)  # "done" at once: auto success everywhere, the sim disagrees
    proc = _eval(copy, tmp_path / "r" / "report.json", "--perturb", "camera")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["auto_success_rate"] == 1.0 and report["success_rate"] == 0.0
    assert report["detection_accuracy"] == 0.0 and report["detection_recall"] is None
    assert report["perturb"] == "camera" and report["camera_perturbation"]["pixel_noise_std"] == 4.0
    assert report["perturb_level"] == "standard" and report["perturb_goal"] == "none"


def test_strong_camera_and_a_goal_photo_under_standard_on_a_shipped_bundle(tmp_path):
    """A shipped bundle (models/drawer_gcbc; its camera is the simulator's 128 x 128 one) on reach, whose expert
    episodes, one per rollout for the goal image, are short. Both perturbations are in the header with every value;
    the rollouts are the same for any --workers; with the goal unperturbed the latent distances differ."""
    shipped = ROOT / "models" / "drawer_gcbc"
    both = ["--perturb", "camera:strong", "--perturb-goal", "camera:standard"]
    proc = _eval(shipped, tmp_path / "a" / "report.json", *both)
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "a" / "report.json").read_text())
    assert report["perturb"] == "camera:strong" and report["perturb_level"] == "strong"
    assert report["camera_perturbation"] == {"pixel_noise_std": 8.0, "brightness": 0.3, "pose_jitter_m": 0.02,
                                             "pose_jitter_rad": 0.04, "contrast": 0.2, "white_balance": 0.1,
                                             "blur_sigma_px": [0.0, 1.5], "jpeg_quality": [30, 90]}
    assert report["perturb_goal"] == "camera" and report["goal_perturb_level"] == "standard"
    assert report["goal_camera_perturbation"] == {"pixel_noise_std": 4.0, "brightness": 0.15, "pose_jitter_m": 0.01,
                                                  "pose_jitter_rad": 0.02, "contrast": 0.0, "white_balance": 0.0,
                                                  "blur_sigma_px": [0.0, 0.0], "jpeg_quality": None}
    assert "--perturb camera:strong, goal image: --perturb-goal camera" in (tmp_path / "a" / "report.md").read_text()
    proc = _eval(shipped, tmp_path / "b" / "report.json", *both, "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    spread = json.loads((tmp_path / "b" / "report.json").read_text())
    assert spread["rollouts"] == report["rollouts"]
    proc = _eval(shipped, tmp_path / "c" / "report.json", "--perturb", "camera:strong")
    assert proc.returncode == 0, proc.stderr
    plain_goal = json.loads((tmp_path / "c" / "report.json").read_text())
    assert plain_goal["perturb_goal"] == "none" and "goal_camera_perturbation" not in plain_goal
    for a, c in zip(report["rollouts"], plain_goal["rollouts"]):
        assert a["final_distance"] != c["final_distance"]  # the same live frames, another goal latent


def test_summary_rates():
    mk = lambda env, auto: Rollout(0, env, auto, 10, 1.0, np.ones(3), np.ones(3))  # noqa: E731
    s = summarise([mk(True, True), mk(True, False), mk(False, False), mk(False, True)])
    assert s["success_rate"] == 0.5 and s["auto_success_rate"] == 0.5
    assert s["detection_accuracy"] == 0.5 and s["detection_recall"] == 0.5 and s["detection_precision"] == 0.5
    low, high = s["success_ci95"]  # Wilson, 2 of 4: centre 0.5, half-width sqrt(1/16 + z^2/64) = 0.3500
    assert low == pytest.approx(0.1500, abs=5e-4) and high == pytest.approx(0.8500, abs=5e-4)


def test_scene_offsets_tell_arm_not_home_from_object_elsewhere():
    """Real sim: the pick_place expert ends with the cube on the plate and the arm back home. From the reset (arm
    home, cube at its start) the TCP is where the goal's is, the cube is not; mid-episode the arm is away."""
    from hypergoal.sim_bridge.episode import run_expert_episode
    from hypergoal.sim_bridge.sim_arm import SimArm

    with SimArm() as sim:
        episode = run_expert_episode(sim, "pick_place", "d0", 10000)
        goal = sim.privileged()
        assert scene_offsets_m(goal, goal) == (0.0, 0.0)
        sim.reset("pick_place", "d0", 10000, render=False)
        start = sim.privileged()
        tcp_m, keypoint_m = scene_offsets_m(start, goal)
        assert tcp_m < 0.03 and keypoint_m > 0.05
        cube_moved_m = np.linalg.norm(start["object_pos"][0] - goal["object_pos"][0])
        assert keypoint_m == pytest.approx(cube_moved_m)  # the plates stay put: the cube is the largest offset
        t = len(episode.eef_pos) // 3  # a third of the way through the demo: the hand is out reaching
        mid = {"eef_pos": episode.eef_pos[t], "object_pos": episode.object_pos[t].reshape(-1, 3)}
        assert scene_offsets_m(mid, goal)[0] > 0.05


def test_goal_stop_tick_needs_hold_consecutive_ticks():
    d = np.array([5.0, 0.5, 0.5, 5.0, 0.5, 0.5, 0.5, 0.5])
    assert goal_stop_tick(d, 1.0, 3) == 6  # the first pair is broken by tick 3
    assert goal_stop_tick(d, 1.0, 2) == 2
    assert goal_stop_tick(d, 0.5, 1) is None  # strictly below, as the loop
    assert goal_stop_tick(d, 6.0, 3) == 2


def test_a_run_to_the_end_predicts_what_any_epsilon_would_do(bundle):
    """Real Policy, loop and sim, lockstep: a run with detection off and a run with epsilon E stop agree — the
    second stops at goal_stop_tick(trace of the first, E) with the success signal the first recorded there."""
    policy = Policy.from_bundle(bundle)
    seeds = [10000, 10001]
    full = evaluate(policy, "reach", "d0", seeds, max_steps=12, progress=False, detection=False, trace_success=True)
    assert all(r.steps == 12 and len(r.success_trace) == 12 and not r.auto_success for r in full)
    epsilon = float(np.median(np.concatenate([r.distances for r in full])))
    hold_ticks = policy.manifest.doc.goal.hold_ticks
    stopped = evaluate(policy, "reach", "d0", seeds, max_steps=12, progress=False, trace_success=True,
                       goal=GoalCheck(epsilon, hold_ticks))
    stopped_any = False
    for a, b in zip(full, stopped):
        tick = goal_stop_tick(a.distances, epsilon, hold_ticks)
        np.testing.assert_allclose(b.distances, a.distances[:b.steps], rtol=1e-6)
        if tick is None:
            assert b.steps == 12 and not b.auto_success
        else:
            stopped_any = True
            assert b.steps == tick + 1 and b.auto_success and b.env_success == a.success_trace[tick]
    assert stopped_any
