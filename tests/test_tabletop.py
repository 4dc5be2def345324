"""The tabletop: one scene, a seeded mixture of goals, an expert per goal kind, success for the goal drawn only.

Real MuJoCo throughout; collection runs the real hypergoal-collect in a subprocess.
"""

import dataclasses
import json
import os
import subprocess
import sys
from itertools import combinations

import cv2
import h5py
import mujoco
import numpy as np
import pytest

from hypergoal.goal_scene import read_goal_scene
from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.sim_bridge.tasks import TASKS, get_task, load_difficulty
from hypergoal.sim_bridge.tasks.tabletop import GOAL_KINDS, GOALS, Tabletop, layout_ok
from hypergoal.sim_bridge.tasks.tabletop_push import (AIM_SHORT_M, ROUTE_MARGIN_M, Obstacle, SweepRoute,
                                                      grid_route, leg_target, segment_clearance_m, stroke_directions)

ENV = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


@pytest.fixture(scope="module")
def arm():
    with SimArm() as a:
        yield a


def first_seed(kind: str, difficulty: str, start: int = 0) -> int:
    """The first seed from ``start`` whose tabletop scene at ``difficulty`` draws a goal of ``kind``."""
    task = Tabletop()
    return next(s for s in range(start, start + 500) if task.make_scene(difficulty, s).goal["kind"] == kind)


def reached(arm) -> list[int]:
    """Indices of every goal of the mixture that the arm's current state completes."""
    return [i for i in range(len(GOALS)) if arm.task.success(arm.model, arm.data, dataclasses.replace(arm.scene,
                                                                                                      target=i))]


def test_registered_as_a_task():
    assert "tabletop" in TASKS and isinstance(get_task("tabletop"), Tabletop)


def test_mixture_covers_every_goal_and_is_deterministic():
    task = Tabletop()
    scenes = [task.make_scene("d1", s) for s in range(120)]
    targets = [s.target for s in scenes]
    assert set(targets) == set(range(len(GOALS)))  # all 12 goals (4 kinds) drawn over 120 seeds
    kinds = [s.goal["kind"] for s in scenes]
    for kind in GOAL_KINDS:  # equal weights in config/tasks.yaml: each kind about a quarter of the time
        assert 15 <= kinds.count(kind) <= 45, (kind, kinds.count(kind))
    assert all(s.goal == GOALS[s.target] for s in scenes)
    assert task.make_scene("d1", 17) == Tabletop().make_scene("d1", 17)
    assert task.make_scene("d1", 17) != task.make_scene("d1", 18)
    # the goal is drawn per difficulty too, as the layout is
    assert [task.make_scene("d0", s).target for s in range(40)] != [task.make_scene("d2", s).target
                                                                    for s in range(40)]


@pytest.mark.parametrize("difficulty", ["d0", "d1", "d2"])
def test_layout_keeps_objects_apart_and_clear_of_the_drawers(difficulty):
    task, level = Tabletop(), load_difficulty(difficulty)
    scenes = [task.make_scene(difficulty, s) for s in range(60)]
    for scene in scenes:
        assert set(scene.poses) == {"cube_a", "cube_b", "plate_a", "plate_b", "zone_a", "zone_b", "cabinet"}
        assert layout_ok(scene.poses)
        for a, b in combinations(scene.poses, 2):
            assert np.hypot(*np.subtract(scene.poses[a][:2], scene.poses[b][:2])) >= level.min_separation_m - 1e-9
    cube_a = np.array([s.poses["cube_a"][:2] for s in scenes])
    assert cube_a.std(axis=0).min() > (0.005 if difficulty == "d0" else 0.015)
    if difficulty == "d2":  # mirrored layouts: cube_a is on either side
        assert (cube_a[:, 1] > 0).any() and (cube_a[:, 1] < 0).any()


@pytest.mark.parametrize("difficulty", ["d0", "d2"])
@pytest.mark.parametrize("kind", GOAL_KINDS)
def test_expert_reaches_exactly_the_goal_drawn(arm, kind, difficulty):
    seed = first_seed(kind, difficulty)
    ep = run_expert_episode(arm, "tabletop", difficulty, seed, record_images=False)
    assert ep.goal == GOALS[ep.target] and ep.goal["kind"] == kind
    assert not ep.success[0]
    assert ep.succeeded, f"{kind} {difficulty} seed {seed}"
    np.testing.assert_allclose(ep.joint_pos[-1], arm.robot.home_rad, atol=0.03)
    # success is judged for the goal drawn: every other goal of the mixture reads False in the final state (the
    # cube on the other plate, the stack the other way round, the other zone, the other drawer)
    assert reached(arm) == [ep.target]


def test_success_is_false_for_the_wrong_plate(arm):
    seed = first_seed("pick_place", "d0")
    run_expert_episode(arm, "tabletop", "d0", seed, record_images=False)
    goal = arm.scene.goal
    other_plate = "plate_b" if goal["plate"] == "plate_a" else "plate_a"
    wrong = GOALS.index({"kind": "pick_place", "cube": goal["cube"], "plate": other_plate})
    assert arm.success()
    assert not arm.task.success(arm.model, arm.data, dataclasses.replace(arm.scene, target=wrong))


def test_a_disturbed_scene_is_no_success(arm):
    """The goal reached, but a drawer the goal does not open pulled out: no success."""
    seed = first_seed("sweep", "d0")
    run_expert_episode(arm, "tabletop", "d0", seed, record_images=False)
    assert arm.success()
    jnt = arm.model.joint("drawer_b_slide")
    arm.data.qpos[jnt.qposadr[0]] = 0.1
    mujoco.mj_forward(arm.model, arm.data)
    assert not arm.success()


def test_goal_image_and_goal_json(tmp_path):
    from hypergoal.sim_bridge.cli import main

    seed = first_seed("stack", "d1")
    out = tmp_path / "goal.png"
    assert main(["goal", "--task", "tabletop", "--difficulty", "d1", "--seed", str(seed), "--out", str(out)]) == 0
    image = cv2.imread(str(out))
    assert image.shape == (128, 128, 3) and image.std() > 5
    scene = read_goal_scene(out.with_suffix(".json"))
    expected = Tabletop().make_scene("d1", seed)
    assert (scene.task, scene.seed, scene.target) == ("tabletop", seed, expected.target)
    assert scene.goal == expected.goal and scene.goal["kind"] == "stack"
    assert set(scene.poses) >= {"cube_a", "plate_b", "cabinet"}


def test_collect_stores_the_goal_with_each_demo(tmp_path):
    out = tmp_path / "demos.hdf5"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.run([sys.executable, "-m", "hypergoal.sim_bridge.collect", "--task", "tabletop",
                           "--difficulty", "d0", "--episodes", "2", "--seed", "3", "--workers", "1", "--out",
                           str(out), "--json"], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    task = Tabletop()
    with h5py.File(out) as f:
        names = sorted(f["data"], key=lambda n: int(n.split("_")[1]))
        assert len(names) == 2
        assert json.loads(f["data"].attrs["object_pos_names"]) == list(Tabletop.keypoint_names)
        for name in names:
            demo = f["data"][name]
            scene = task.make_scene("d0", int(demo.attrs["seed"]))
            assert demo.attrs["target"] == scene.target
            assert demo.attrs["goal_kind"] == scene.goal["kind"]
            assert json.loads(demo.attrs["goal"]) == scene.goal
            assert demo["obs/object_pos"].shape[1] == 3 * len(Tabletop.keypoint_names)
            assert demo["rewards"][-1] == 1.0


# -- the sweep expert's route -------------------------------------------------------------------------------------
def _route(zone_xy) -> SweepRoute:
    return SweepRoute(cube="cube_a", zone_xy=np.array(zone_xy), zone_half_m=0.05, forward=np.array([1.0, 0.0]),
                      handle_gap_m=lambda p: 0.71 - float(p[0]), obstacles=lambda arm: [])


def test_sweep_route_goes_around_the_other_cube():
    route, cube = _route((0.58, 0.10)), np.array([0.44, -0.08])
    aim = np.array([0.58 - AIM_SHORT_M, 0.10])
    np.testing.assert_allclose(leg_target(route, cube, []), aim)  # nothing in the way: straight at the aim point
    other = Obstacle(np.array([0.44, 0.08]), 0.075, 0.065)  # the other cube between the cube and its zone
    keep_m = 0.075 + ROUTE_MARGIN_M
    path = grid_route(route, cube, aim, [other])
    np.testing.assert_allclose(path[0], cube) and np.testing.assert_allclose(path[-1], aim)
    assert all(np.linalg.norm(p - other.centre_xy) >= keep_m - 1e-9 for p in path[1:])
    length = sum(np.linalg.norm(b - a) for a, b in zip(path, path[1:]))
    assert np.linalg.norm(aim - cube) < length < 0.30  # around it, not far round (the straight way: 0.2 m)
    # stroke by stroke: each to the farthest point in clear sight, which keeps the margin all along
    at = cube
    for _ in range(4):
        target = leg_target(route, at, [other])
        assert segment_clearance_m(at, target, other.centre_xy) >= keep_m - 1e-9
        at = target
        if np.allclose(at, aim):
            break
    np.testing.assert_allclose(at, aim)
    # the aim point walled off (an obstacle around it): no route, and the next stroke is planned at the aim point
    wall = Obstacle(aim.copy(), 0.05, 0.065)
    assert grid_route(route, cube, aim, [wall]) is None
    np.testing.assert_allclose(leg_target(route, cube, [wall]), aim)


def test_stroke_directions_push_straight_at_the_target_then_along_the_faces():
    to_go = np.array([0.1, 0.1])  # 45 deg; the cube turned by 10 deg
    directions = stroke_directions(np.radians(10.0), to_go)
    assert len(directions) == 5
    np.testing.assert_allclose(directions[0], to_go / np.linalg.norm(to_go))
    for k, direction in enumerate(directions[1:]):
        angle = np.radians(10.0 + 90.0 * k)
        np.testing.assert_allclose(direction, [np.cos(angle), np.sin(angle)], atol=1e-12)


@pytest.mark.parametrize("difficulty,seed", [("d0", 5003), ("d0", 5058), ("d1", 5047)])
def test_crossing_sweeps_leave_the_drawers_closed(arm, difficulty, seed):
    """Sweeps into the zone on the other side, which the expert before tabletop_push failed (a drawer pulled
    open by a stroke that came down beside the handles, or the other cube knocked): each stroke starts in front of
    the handles, and the scene ends with the goal and nothing else."""
    ep = run_expert_episode(arm, "tabletop", difficulty, seed, record_images=False)
    assert ep.goal["kind"] == "sweep" and ep.goal["cube"][-1] != ep.goal["zone"][-1]  # a crossing
    assert ep.succeeded and reached(arm) == [ep.target]
    assert max(arm.task._drawer.opening_m(arm.data)) < 0.005
    travel = np.linalg.norm(np.diff(ep.object_pos[:, :6].reshape(len(ep.actions), 2, 3)[:, :, :2], axis=0), axis=2)
    assert travel.sum(axis=0).max() > 0.15  # the cube went across


# -- training and evaluation on tabletop demos --------------------------------------------------------------------
@pytest.fixture(scope="module")
def tabletop_bundle(tmp_path_factory):
    """Three collected d0 demos (sweep, pick_place, pick_place), a hypergoal-train smoke run on them with the
    tabletop's recipe (config/train/tabletop.yaml, picked by the demos' task), exported as a bundle (checkpoint and
    bundle paths)."""
    root = tmp_path_factory.mktemp("tabletop_train")
    demos, ckpt, bundle = root / "demos.hdf5", root / "model.pt", root / "bundle"
    steps = [
        ["hypergoal.sim_bridge.collect", "--task", "tabletop", "--difficulty", "d0", "--episodes", "3", "--seed", "3",
         "--workers", "1", "--out", str(demos)],
        ["hypergoal.training.cli", "--data", str(demos), "--out", str(ckpt), "--max-steps", "2"],
        # three demos leave no held-out frames to calibrate the goal threshold on: one is given
        ["hypergoal.export.cli", str(ckpt), "--out", str(bundle), "--epsilon", "1.0"],
    ]
    for argv in steps:
        proc = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, env=ENV, timeout=900)
        assert proc.returncode == 0, (argv[0], proc.stderr[-2000:])
    return ckpt, bundle


def test_tabletop_recipe_trains_on_tabletop_demos(tabletop_bundle):
    import torch

    ckpt = torch.load(tabletop_bundle[0], weights_only=False)
    weights = ckpt["config"]["losses"]["privileged_weights"]
    # hand xyz + 8 keypoints xyz + grasp; both cubes' x and y weighted 5x (the recipe's), everything else 1
    assert ckpt["dims"]["privileged_dim"] == 3 + 3 * len(Tabletop.keypoint_names) + 1 == len(weights) == 28
    assert [i for i, w in enumerate(weights) if w != 1] == [3, 4, 6, 7] and weights[3] == 5
    assert ckpt["config"]["data"]["chunk"] == 8 and ckpt["config"]["augment_pad_px"] == 3  # the extended recipe


def test_eval_reports_success_and_detection_per_goal_kind(tabletop_bundle, tmp_path):
    out = tmp_path / "report.json"
    proc = subprocess.run([sys.executable, "-m", "hypergoal.evaluation.evaluate", "--bundle", str(tabletop_bundle[1]),
                           "--task", "tabletop", "--difficulty", "d0", "--episodes", "4", "--seed", "10000",
                           "--max-steps", "4", "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, env=ENV, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(out.read_text())
    task = Tabletop()
    kinds = [task.make_scene("d0", s).goal["kind"] for s in range(10000, 10004)]
    assert kinds == ["drawer", "stack", "sweep", "stack"]
    assert [r["goal_kind"] for r in report["rollouts"]] == kinds
    per_kind = report["per_goal_kind"]
    assert list(per_kind) == ["drawer", "stack", "sweep"]
    assert [per_kind[k]["episodes"] for k in per_kind] == [1, 2, 1]
    for kind, rates in per_kind.items():
        of_kind = [r for r in report["rollouts"] if r["goal_kind"] == kind]
        assert rates["success_rate"] == np.mean([r["env_success"] for r in of_kind])
        assert rates["auto_success_rate"] == np.mean([r["auto_success"] for r in of_kind])
        assert rates["detection_accuracy"] == np.mean([r["env_success"] == r["auto_success"] for r in of_kind])
    assert report["episodes"] == 4  # and the pooled figures are still there
    assert report["success_rate"] == np.mean([r["env_success"] for r in report["rollouts"]])
    md = out.with_suffix(".md").read_text()
    assert "| goal kind | episodes |" in md and "| stack | 2 |" in md
    assert "stack: success" in proc.stdout + proc.stderr
