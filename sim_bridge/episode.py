"""One scripted-expert episode: plan, execute (optionally with DART noise), record every frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hypergoal.sim_bridge.expert import Expert
from hypergoal.sim_bridge.randomize import to_json
from hypergoal.sim_bridge.sim_arm import SimArm

#: second seed component of the DART noise stream, so it is independent of the scene drawn from ``seed``
NOISE_RNG_STREAM = 104729
#: second seed component of the draw that decides whether (and in which direction) a demo misses its first grasp
MISS_RNG_STREAM = 7919


@dataclass
class Episode:
    """Per-frame arrays of one demo (T frames). Action t is the expert's clean target given observation t.

    images (T, H, W, 3) uint8 (shape (T, 0, 0, 3) when recorded without images); joint_pos (T, 7) [rad]; gripper
    (T, 1) opening; actions (T, 8) = 7 joint targets [rad] + gripper opening command; eef_pos (T, 3) [m];
    object_pos (T, 3K) [m], the task's K keypoints flattened; grasp (T, 1) in {0, 1}; success (T,) bool at
    observation t, except the last, which is judged after the last action; imitate (T,) bool, False for the
    actions of a deliberately missed grasp (see :class:`Expert`). ``target`` is the scene's goal candidate (0 or
    1); ``action_noise_rad`` the DART sigma the demo was run with; ``miss_offset_m`` [m] the signed offset of the
    missed first grasp along the hand's x axis, or None; ``scene_draw`` the scene randomisation the frames were
    rendered under (``SimArm(randomize=...)``, :func:`hypergoal.sim_bridge.randomize.to_json`), or None;
    ``goal`` the goal drawn (``kind`` and its objects) for a task with a mixture of goals (tabletop), else None.
    """

    task: str
    difficulty: str
    seed: int
    target: int
    action_noise_rad: float
    images: np.ndarray
    joint_pos: np.ndarray
    gripper: np.ndarray
    actions: np.ndarray
    eef_pos: np.ndarray
    object_pos: np.ndarray
    grasp: np.ndarray
    success: np.ndarray
    imitate: np.ndarray
    miss_offset_m: float | None = None
    scene_draw: dict | None = None
    goal: dict[str, str] | None = None

    @property
    def succeeded(self) -> bool:
        """Whether the state the last action left completes the task."""
        return bool(self.success[-1])

    @property
    def num_samples(self) -> int:
        """T, the number of frames (and actions)."""
        return len(self.actions)


def miss_offset_for(seed: int, miss_fraction: float, distance_m: float) -> float | None:
    """Whether demo ``seed`` misses its first grasp (with probability ``miss_fraction``) and, if so, the signed
    offset [m] of that grasp along the hand's x axis: ``distance_m`` to a side drawn from ``seed`` too."""
    rng = np.random.default_rng([seed, MISS_RNG_STREAM])
    missed, side = rng.random() < miss_fraction, rng.choice([-1.0, 1.0])
    return float(side * distance_m) if missed else None


def run_expert_episode(arm: SimArm, task: str, difficulty: str, seed: int, action_noise_rad: float = 0.0,
                       miss_fraction: float = 0.0, *, record_images: bool = True) -> Episode:
    """Run the scripted expert on the scene ``seed`` determines. In free space (``Expert.noise_allowed``) the arm
    executes target + N(0, sigma) per joint (DART); the stored action is always the clean target; the noise stream
    is seeded by ``seed`` too. With probability ``miss_fraction`` (drawn from ``seed``) the expert first closes
    the gripper ``expert.miss_offset_m`` beside the object and then recovers (tasks without a grasp are unchanged).
    ``record_images=False`` skips rendering (the physics is identical) for success statistics. The arm's scene
    randomisation (``SimArm(randomize=...)``) changes only what the camera sees, never the actions."""
    obs = arm.reset(task, difficulty, seed, render=record_images)
    miss_offset_m = miss_offset_for(seed, miss_fraction, arm.cfg.expert.miss_offset_m)
    expert = Expert(arm, arm.task.plan(arm.model, arm.data, arm.scene), miss_offset_m=miss_offset_m)
    noise_rng = np.random.default_rng([seed, NOISE_RNG_STREAM])
    frames: dict[str, list] = {k: [] for k in ("images", "joint_pos", "gripper", "eef_pos", "object_pos", "grasp",
                                               "success", "actions", "imitate")}
    for _ in range(arm.cfg.max_episode_steps):
        action = expert.act()
        if action is None:
            break
        frames["actions"].append(action)
        frames["imitate"].append(expert.imitate)
        priv = arm.privileged()
        frames["images"].append(obs.image)
        frames["joint_pos"].append(obs.joint_pos_rad)
        frames["gripper"].append([obs.gripper])
        frames["eef_pos"].append(priv["eef_pos"])
        frames["object_pos"].append(priv["object_pos"].ravel())
        frames["grasp"].append(priv["grasp"])
        frames["success"].append(arm.success())
        joint_targets, gripper = action[:-1], float(action[-1])
        noisy = action_noise_rad > 0 and expert.noise_allowed
        executed = joint_targets + (noise_rng.normal(0.0, action_noise_rad, len(joint_targets)) if noisy else 0.0)
        arm.apply(executed, gripper)
        obs = arm.observe(render=record_images)
    if not frames["actions"]:
        raise RuntimeError(f"the {task} expert planned no action for seed {seed}; its plan must hold a segment.")
    frames["success"][-1] = arm.success()  # judged on the state the last action left
    arrays = {k: np.asarray(v) for k, v in frames.items()}
    if arrays["imitate"].all():  # the plan had no grasp to miss (sweep, drawer, reach)
        miss_offset_m = None
    return Episode(task=task, difficulty=difficulty, seed=seed, target=arm.scene.target,
                   action_noise_rad=action_noise_rad, actions=arrays["actions"].astype(np.float32),
                   images=arrays["images"].astype(np.uint8), joint_pos=arrays["joint_pos"].astype(np.float32),
                   gripper=arrays["gripper"].astype(np.float32), eef_pos=arrays["eef_pos"].astype(np.float32),
                   object_pos=arrays["object_pos"].astype(np.float32), grasp=arrays["grasp"].astype(np.float32),
                   success=arrays["success"].astype(bool), imitate=arrays["imitate"].astype(bool),
                   miss_offset_m=miss_offset_m,
                   scene_draw=None if arm.scene_draw is None else to_json(arm.scene_draw), goal=arm.scene.goal)
