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
