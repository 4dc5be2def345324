"""The simulated tabletop: scenes load, success signals are honest, seeds determine everything, goals matter."""

import numpy as np
import pytest

from hypergoal.errors import UsageError
from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import CameraPerturbation, SimArm
from hypergoal.sim_bridge.tasks import TASKS, get_task


@pytest.fixture(scope="module")
def arm():
    with SimArm() as a:
        yield a


@pytest.mark.parametrize("task", list(TASKS))
def test_scene_loads_and_observes(arm, task):
    obs = arm.reset(task, "d0", 0)
    assert obs.image.shape == (128, 128, 3) and obs.image.dtype == np.uint8
    assert obs.image.std() > 5  # a real rendered scene, not a blank frame
    np.testing.assert_allclose(obs.joint_pos_rad, arm.robot.home_rad, atol=0.02)
    assert obs.gripper == pytest.approx(1.0, abs=0.02)
    assert not arm.success()


@pytest.mark.parametrize("task", list(TASKS))
@pytest.mark.parametrize("difficulty", ["d0", "d2"])
def test_expert_finishes_what_reset_has_not(arm, task, difficulty):
    ep = run_expert_episode(arm, task, difficulty, seed=11)
    assert not ep.success[0]
    assert ep.succeeded
    if get_task(task).ends_at_home():
        np.testing.assert_allclose(ep.joint_pos[-1], arm.robot.home_rad, atol=0.03)
    assert ep.actions.shape == (ep.num_samples, 8)
    assert np.all((ep.actions[:, 7] >= 0) & (ep.actions[:, 7] <= 1))


def test_the_hand_never_rests_between_waypoints(arm):
    """Blending: the commanded arm stands still only while the gripper acts (a dwell after its command changed)
    and in the final settle at home."""
    ep = run_expert_episode(arm, "pick_place", "d0", seed=3)
    still = np.abs(np.diff(ep.actions[:, :7], axis=0)).max(axis=1) < 1e-6
    changes = np.nonzero(np.diff(ep.actions[:, 7]))[0]
    dwell = int(round(arm.cfg.expert.grasp_dwell_s * arm.cfg.control_hz))
    settle = int(round(arm.cfg.expert.settle_s * arm.cfg.control_hz))
    for tick in np.nonzero(still[:-settle])[0]:
        assert np.any((tick - changes >= 0) & (tick - changes <= dwell)), f"idle hand at tick {tick}"
    assert len(changes) == 2  # close on the cube, open over the plate


def test_same_seed_same_demo_bit_for_bit():
    with SimArm() as a, SimArm() as b:
        ep1 = run_expert_episode(a, "stack", "d1", seed=5, action_noise_rad=0.03)
        ep2 = run_expert_episode(b, "stack", "d1", seed=5, action_noise_rad=0.03)
    assert np.array_equal(ep1.images, ep2.images)
    assert np.array_equal(ep1.actions, ep2.actions)
    assert np.array_equal(ep1.joint_pos, ep2.joint_pos)


def test_noise_moves_the_arm_but_not_the_labels(arm):
    clean = run_expert_episode(arm, "reach", "d0", seed=2)
    noisy = run_expert_episode(arm, "reach", "d0", seed=2, action_noise_rad=0.03)
    n = min(clean.num_samples, noisy.num_samples)
    deviation = np.abs(noisy.joint_pos[:n] - clean.joint_pos[:n]).max()
    assert 0.005 < deviation < 0.2
    # labels stay smooth targets: no tick-to-tick jumps of the size of the noise
    assert np.abs(np.diff(noisy.actions[:, :7], axis=0)).max() < 0.05


def test_seeds_choose_layout_and_goal(arm):
    task = get_task("pick_place")
    scenes = [task.make_scene("d1", s) for s in range(60)]
    targets = np.array([s.target for s in scenes])
    assert 15 <= targets.sum() <= 45  # the goal picks either plate about half the time
    cubes = np.array([s.poses["cube"][:2] for s in scenes])
    assert cubes.std(axis=0).min() > 0.01
    assert task.make_scene("d1", 7) == task.make_scene("d1", 7)


@pytest.mark.parametrize("task", ["pick_place", "stack", "sweep", "drawer"])
def test_goal_image_shows_which_candidate(arm, task):
    """Two seeds with different targets end in visibly different arrangements; the goal is not redundant."""
    t = get_task(task)
    seeds = {t.make_scene("d0", s).target: s for s in range(20)}
    finals = [run_expert_episode(arm, task, "d0", seeds[k]).images[-1].astype(int) for k in (0, 1)]
    assert np.abs(finals[0] - finals[1]).mean() > 1.0


def test_difficulty_widens_randomisation():
    task = get_task("pick_place")
    spread = {d: np.std([task.make_scene(d, s).poses["cube"][0] for s in range(80)]) for d in ("d0", "d1", "d2")}
    assert spread["d0"] < spread["d1"] < spread["d2"]


def test_unknown_names_list_the_choices(arm):
    with pytest.raises(UsageError, match="tasks are: pick_place"):
        arm.reset("juggle", "d0", 0)
    with pytest.raises(UsageError, match="difficulties are: d0, d1, d2"):
        arm.reset("reach", "d9", 0)


def test_non_finite_command_holds_position(arm):
    arm.reset("reach", "d0", 0)
    before = arm.joint_pos_rad()
    applied, _ = arm.apply(np.full(7, np.nan), 0.5)
    assert np.all(np.isfinite(applied))
    np.testing.assert_allclose(arm.joint_pos_rad(), before, atol=1e-3)


def test_camera_perturbations_are_off_by_default_and_change_the_image():
    with SimArm() as plain, SimArm(camera_perturbation=CameraPerturbation(pixel_noise_std=8, brightness=0.3,
                                                                          pose_jitter_m=0.02)) as shaken:
        a = plain.reset("pick_place", "d0", 4).image.astype(int)
        b = shaken.reset("pick_place", "d0", 4).image.astype(int)
        again = plain.reset("pick_place", "d0", 4).image.astype(int)
    assert np.array_equal(a, again)
    assert np.abs(a - b).mean() > 3


def test_rendering_does_not_change_the_physics(arm):
    with_images = run_expert_episode(arm, "sweep", "d1", seed=9, action_noise_rad=0.03)
    without = run_expert_episode(arm, "sweep", "d1", seed=9, action_noise_rad=0.03, record_images=False)
    assert np.array_equal(with_images.actions, without.actions)
    assert np.array_equal(with_images.joint_pos, without.joint_pos)
    assert with_images.succeeded == without.succeeded


def test_noise_only_in_free_space(arm):
    """DART noise is allowed only while the hand moves with its target above noise_above_m."""
    from hypergoal.sim_bridge.expert import Expert

    arm.reset("pick_place", "d0", 6)
    expert = Expert(arm, arm.task.plan(arm.model, arm.data, arm.scene))
    allowed, heights = [], []
    while (action := expert.act()) is not None:
        allowed.append(expert.noise_allowed)
        heights.append(expert._target_z)
        arm.apply(action[:7], action[7])
    allowed, heights = np.array(allowed), np.array(heights)
    threshold = arm.cfg.expert.noise_above_m
    assert allowed.mean() > 0.3  # most of the transit is perturbed
    assert np.all(heights[allowed] >= threshold)
    assert not allowed[heights < threshold].any()
    assert not allowed[-int(arm.cfg.expert.settle_s * arm.cfg.control_hz):].any()  # the settle at home is clean
