"""stack: put one cube on the other; the goal image shows which cube ends on top."""

from __future__ import annotations

import mujoco
import numpy as np

from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge.expert import GoHome, pick, place_in_hand
from hypergoal.sim_bridge.tasks import objects
from hypergoal.sim_bridge.tasks.base import Difficulty, Scene, Task, sample_layout, set_free_pose

HOVER_Z_M = 0.16
# TCP 6 mm below the cube centre: the finger tips (about 15 mm below the TCP) reach down to the table, so the
# whole finger pad holds the cube
GRASP_Z_M = C.CUBE_HALF_M - 0.006
RELEASE_ABOVE_CUBE_M = 0.004  # gap under the top cube when it is let go
GRASP_TRIES = 3             # a grasp that misses the cube is retried where the cube is now
CUBES = ("cube_a", "cube_b")
# success: the top cube's centre within ON_TOP_TOLERANCE_M of one cube height above the bottom cube's, which
# rests on the table (centre at most RESTING_TOLERANCE_M above its resting height)
ON_TOP_TOLERANCE_M = 0.008
RESTING_TOLERANCE_M = 0.005


class Stack(Task):
    name = "stack"
    keypoint_names = CUBES
    grasp_geoms = ("cube_a_geom", "cube_b_geom")

    def add_objects(self, spec: mujoco.MjSpec) -> None:
        objects.add_cube(spec, "cube_a", objects.RED)
        objects.add_cube(spec, "cube_b", objects.GREEN)

    def sample(self, rng: np.random.Generator, level: Difficulty):
        nominal = {"cube_a": (0.5, -0.12), "cube_b": (0.5, 0.12)}
        return int(rng.integers(2)), sample_layout(rng, nominal, level, mirror_pairs=(CUBES,))

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
        for cube in CUBES:
            x, y, yaw = scene.poses[cube]
            set_free_pose(model, data, f"{cube}_joint", np.array([x, y, C.CUBE_HALF_M]), yaw)

    def roles(self, scene: Scene) -> tuple[str, str]:
        """(top cube, bottom cube) for the scene's target: target 0 puts cube_a on cube_b."""
        return (CUBES[0], CUBES[1]) if scene.target == 0 else (CUBES[1], CUBES[0])

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        top_name, bottom_name = self.roles(scene)
        top, bottom = data.site(top_name).xpos, data.site(bottom_name).xpos
        aligned = np.linalg.norm(top[:2] - bottom[:2]) < C.CUBE_HALF_M
        on_top = abs(top[2] - bottom[2] - 2 * C.CUBE_HALF_M) < ON_TOP_TOLERANCE_M
        bottom_down = bottom[2] < C.CUBE_HALF_M + RESTING_TOLERANCE_M
        return bool(aligned and on_top and bottom_down)

    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        top_name, bottom_name = self.roles(scene)
        place_z = 3 * C.CUBE_HALF_M + RELEASE_ABOVE_CUBE_M

        def place(arm, yaw: float) -> list:
            return place_in_hand(arm, top_name, (*arm.data.site(bottom_name).xpos[:2], place_z), HOVER_Z_M, yaw)

        return [*pick(top_name, GRASP_Z_M, HOVER_Z_M, GRASP_TRIES, place), GoHome()]
