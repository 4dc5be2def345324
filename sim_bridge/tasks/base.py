"""The task interface: objects added to the scene, a seeded scene sampler, a success signal, an expert plan."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from hypergoal.config import load_tasks_config
from hypergoal.errors import ConfigError, UsageError

DIFFICULTIES = ("d0", "d1", "d2")
#: layouts drawn before :func:`sample_layout` gives up on keeping the objects apart
MAX_LAYOUT_DRAWS = 1000


@dataclass(frozen=True)
class Difficulty:
    """Randomisation ranges of one level (``config/tasks.yaml``): [m], [rad]."""

    name: str
    position_jitter_m: float
    yaw_jitter_rad: float
    mirror_layout: bool
    min_separation_m: float


def load_difficulty(name: str) -> Difficulty:
    """Load difficulty ``name`` (d0, d1 or d2) from ``config/tasks.yaml`` (validated by its schema,
    :class:`hypergoal.config.TasksFile`)."""
    tasks = load_tasks_config()
    if name not in tasks.difficulties:
        raise UsageError(f"unknown difficulty {name!r}; difficulties are: {', '.join(sorted(tasks.difficulties))}.")
    level = tasks.difficulties[name]
    return Difficulty(name=name, position_jitter_m=level.position_jitter_m, yaw_jitter_rad=level.yaw_jitter_rad,
                      mirror_layout=level.mirror_layout, min_separation_m=tasks.min_separation_m)


@dataclass(frozen=True)
class Scene:
    """One sampled scene. ``target`` says which of the task's goal candidates the expert completes (0 or 1; a
    task with a mixture of goals, tabletop, indexes its list of goals).

    ``poses`` maps an object name to (x [m], y [m], yaw [rad]) on the table. ``goal``: for a task with a mixture of
    goals, the goal drawn (``kind`` and its arguments, object names); None for the others.
    """

    task: str
    difficulty: str
    seed: int
    target: int
    poses: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    goal: dict[str, str] | None = None

    def to_json(self) -> dict[str, Any]:
        """The scene as JSON-ready values (``goal.json``); ``goal`` only where the task has one."""
        out = {"task": self.task, "difficulty": self.difficulty, "seed": self.seed, "target": self.target,
               "poses": {k: list(v) for k, v in self.poses.items()}}
        if self.goal is not None:
            out["goal"] = dict(self.goal)
        return out


def sample_layout(rng: np.random.Generator, nominal: dict[str, tuple[float, float]], level: Difficulty,
                  *, mirror_pairs: tuple[tuple[str, str], ...] = ()) -> dict[str, tuple[float, float, float]]:
    """Jitter nominal (x, y) positions and yaws, keeping every pair of objects ``min_separation_m`` apart.

    With ``level.mirror_layout`` each pair in ``mirror_pairs`` swaps places with probability 1/2.
    """
    base = dict(nominal)
    if level.mirror_layout:
        for a, b in mirror_pairs:
            if rng.random() < 0.5:
                base[a], base[b] = base[b], base[a]
    for _ in range(MAX_LAYOUT_DRAWS):
        poses = {}
        for name, (x, y) in base.items():
            dx, dy = rng.uniform(-level.position_jitter_m, level.position_jitter_m, size=2)
            yaw = rng.uniform(-level.yaw_jitter_rad, level.yaw_jitter_rad)
            poses[name] = (float(x + dx), float(y + dy), float(yaw))
        points = np.array([p[:2] for p in poses.values()])
        gaps = np.linalg.norm(points[:, None] - points[None], axis=-1) + np.eye(len(points)) * 1e9
        if gaps.min() >= level.min_separation_m:
            return poses
    raise ConfigError(f"could not place the objects {level.min_separation_m} m apart in {MAX_LAYOUT_DRAWS} draws at "
                      f"{level.name}; lower min_separation_m in config/tasks.yaml.")


def yaw_quat(yaw_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw_rad`` about world z."""
    return np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])


def set_free_pose(model: mujoco.MjModel, data: mujoco.MjData, joint: str, pos: np.ndarray, yaw: float) -> None:
    """Place a free-jointed body at ``pos`` [m] with ``yaw`` [rad], at rest."""
    jnt = model.joint(joint)
    adr, dof = jnt.qposadr[0], jnt.dofadr[0]
    data.qpos[adr:adr + 3] = pos
    data.qpos[adr + 3:adr + 7] = yaw_quat(yaw)
    data.qvel[dof:dof + 6] = 0.0


def set_static_pose(model: mujoco.MjModel, body: str, pos: np.ndarray, yaw: float) -> None:
    """Move a body without joints (plate, zone, cabinet) to ``pos`` [m] with ``yaw`` [rad]."""
    bid = model.body(body).id
    model.body_pos[bid] = pos
    model.body_quat[bid] = yaw_quat(yaw)


class Task(ABC):
    """A tabletop task with two goal candidates. Subclasses are registered by ``name``."""

    name: str = ""
    #: names of the sites returned by :meth:`keypoints`, in order
    keypoint_names: tuple[str, ...] = ()
    #: geoms the fingers can hold (``SimArm.grasped`` reports both fingers touching one of them)
    grasp_geoms: tuple[str, ...] = ()

    @abstractmethod
    def add_objects(self, spec: mujoco.MjSpec) -> None:
        """Add this task's bodies to the world body of ``spec``."""

    @abstractmethod
    def sample(self, rng: np.random.Generator, level: Difficulty) -> tuple[int, dict[str, tuple[float, float, float]]]:
        """Draw (target index, object poses) for one scene."""

    @abstractmethod
    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
        """Put the objects where ``scene`` says (model fields for static bodies, qpos for free ones)."""

    @abstractmethod
    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        """Whether the task is done for the scene's target, from simulator state."""

    @abstractmethod
    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        """The scripted expert's segments (``sim_bridge.expert``) for this scene, from its initial state."""

    def keypoints(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """World positions of the ``keypoint_names`` sites, shape (n_keypoints, 3) [m]."""
        out = np.empty((len(self.keypoint_names), 3))
        for i, name in enumerate(self.keypoint_names):
            out[i] = data.site(name).xpos
        return out

    def ends_at_home(self) -> bool:
        """Whether the expert returns the arm home (all tasks but reach, whose goal is an arm pose)."""
        return True

    def make_scene(self, difficulty: str, seed: int) -> Scene:
        """The scene that ``seed`` fully determines at ``difficulty``."""
        level = load_difficulty(difficulty)
        rng = np.random.default_rng([seed, DIFFICULTIES.index(difficulty), _task_code(self.name)])
        target, poses = self.sample(rng, level)
        return Scene(task=self.name, difficulty=difficulty, seed=seed, target=target, poses=poses)


def _task_code(name: str) -> int:
    """A stable per-task seed component (Python's ``hash`` of a string changes from run to run)."""
    return sum((i + 1) * ord(c) for i, c in enumerate(name))
