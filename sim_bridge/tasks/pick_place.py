"""pick_place: put the cube onto one of two plates; the goal image shows which."""

from __future__ import annotations

import mujoco
import numpy as np

from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge.expert import GoHome, pick, place_in_hand
from hypergoal.sim_bridge.tasks import objects
from hypergoal.sim_bridge.tasks.base import Difficulty, Scene, Task, sample_layout, set_free_pose, set_static_pose

PLATE_RADIUS_M = 0.06
PLATE_HALF_HEIGHT_M = 0.005
HOVER_Z_M = 0.15
# TCP 6 mm below the cube centre: the finger tips (about 15 mm below the TCP) reach down to the table, so the
# whole finger pad holds the cube
GRASP_Z_M = C.CUBE_HALF_M - 0.006
RELEASE_ABOVE_PLATE_M = 0.004
GRASP_TRIES = 3             # a grasp that misses the cube is retried where the cube is now
PLATES = ("plate_a", "plate_b")
# success: the cube centre at least ON_PLATE_MARGIN_M inside the plate's rim, and at most RESTING_TOLERANCE_M above
# its height when resting on the plate
ON_PLATE_MARGIN_M = 0.01
RESTING_TOLERANCE_M = 0.006


class PickPlace(Task):
    name = "pick_place"
    keypoint_names = ("cube", "plate_a", "plate_b")
    grasp_geoms = ("cube_geom",)

    def add_objects(self, spec: mujoco.MjSpec) -> None:
        objects.add_cube(spec, "cube", objects.RED)
        objects.add_disc(spec, "plate_a", objects.BLUE, PLATE_RADIUS_M, PLATE_HALF_HEIGHT_M)
        objects.add_disc(spec, "plate_b", objects.YELLOW, PLATE_RADIUS_M, PLATE_HALF_HEIGHT_M)

    def sample(self, rng: np.random.Generator, level: Difficulty):
        nominal = {"cube": (0.52, 0.0), "plate_a": (0.46, -0.19), "plate_b": (0.46, 0.19)}
        poses = sample_layout(rng, nominal, level, mirror_pairs=(("plate_a", "plate_b"),))
        return int(rng.integers(2)), poses

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
        x, y, yaw = scene.poses["cube"]
        set_free_pose(model, data, "cube_joint", np.array([x, y, C.CUBE_HALF_M]), yaw)
        for plate in PLATES:
            px, py, _ = scene.poses[plate]
            set_static_pose(model, plate, np.array([px, py, PLATE_HALF_HEIGHT_M]), 0.0)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        cube = data.site("cube").xpos
        plate = data.site(PLATES[scene.target]).xpos
        on_plate = np.linalg.norm(cube[:2] - plate[:2]) < PLATE_RADIUS_M - ON_PLATE_MARGIN_M
        resting = cube[2] < 2 * PLATE_HALF_HEIGHT_M + C.CUBE_HALF_M + RESTING_TOLERANCE_M
        return bool(on_plate and resting)

    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        px, py, _ = scene.poses[PLATES[scene.target]]
        place_z = 2 * PLATE_HALF_HEIGHT_M + C.CUBE_HALF_M + RELEASE_ABOVE_PLATE_M
        return [
            *pick("cube", GRASP_Z_M, HOVER_Z_M, GRASP_TRIES,
                  lambda arm, yaw: place_in_hand(arm, "cube", (px, py, place_z), HOVER_Z_M, yaw)),
            GoHome(),
        ]
