"""reach (smoke tests): bring the hand to one of two floating markers; the goal image shows the hand at it.

The one task whose expert ends away from home: its goal is an arm pose, not an arrangement of objects.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge.expert import Grip, Move
from hypergoal.sim_bridge.tasks import objects
from hypergoal.sim_bridge.tasks.base import Difficulty, Scene, Task, sample_layout, set_static_pose

MARKER_Z_M = 0.15
MARKER_RADIUS_M = 0.02
REACHED_M = 0.02
MARKERS = ("marker_a", "marker_b")


class Reach(Task):
    name = "reach"
    keypoint_names = MARKERS

    def add_objects(self, spec: mujoco.MjSpec) -> None:
        objects.add_marker(spec, "marker_a", objects.BLUE, MARKER_RADIUS_M)
        objects.add_marker(spec, "marker_b", objects.YELLOW, MARKER_RADIUS_M)

    def sample(self, rng: np.random.Generator, level: Difficulty):
        nominal = {"marker_a": (0.5, -0.16), "marker_b": (0.5, 0.16)}
        return int(rng.integers(2)), sample_layout(rng, nominal, level, mirror_pairs=(MARKERS,))

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
        for name in MARKERS:
            x, y, _ = scene.poses[name]
            set_static_pose(model, name, np.array([x, y, MARKER_Z_M]), 0.0)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        tcp = data.site(C.TCP_SITE).xpos
        return bool(np.linalg.norm(tcp - data.site(MARKERS[scene.target]).xpos) < REACHED_M)

    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        x, y, _ = scene.poses[MARKERS[scene.target]]
        # Two gripper dwells (no change of opening) hold the hand at the marker so the final frame is at rest.
        return [Move(((x, y, MARKER_Z_M),), 0.0, gripper=1.0), Grip(1.0), Grip(1.0)]

    def ends_at_home(self) -> bool:
        return False
