"""sweep: push the cube with the closed gripper into one of two marked zones; the goal image shows which.

The expert pushes in straight strokes, each along the cube face normal that points most toward the zone, with
the fingers' broad side flat against that face: a face-on push translates a cube without turning it, and the
next stroke (planned from where the cube really is) takes out what the last one left sideways.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge.expert import GoHome, Move, Replan, nearest_equivalent_yaw
from hypergoal.sim_bridge.tasks import objects
from hypergoal.sim_bridge.tasks.base import Difficulty, Scene, Task, sample_layout, set_free_pose, set_static_pose

ZONE_HALF_M = 0.05
ZONES = ("zone_a", "zone_b")
HOVER_Z_M = 0.12
PUSH_Z_M = C.CUBE_HALF_M + 0.004
# The closed fingers push with their broad side: along the TCP's x axis (across the closing axis) the pair is a
# 5 cm wide face, wider than the cube, which squares the cube up instead of spinning it.
PUSHER_HALF_M = 0.02      # the fingers reach this far from the TCP along its x axis
APPROACH_GAP_M = 0.03     # free space between pusher and cube before a stroke starts
PUSH_SPEED_M_S = 0.12
DONE_M = 0.015            # the cube centre is this close to the zone centre: stop pushing
MAX_STROKES = 5
RETREAT_M = 0.02          # back off along the stroke before lifting
RESTING_TOLERANCE_M = 0.005  # success: the cube centre at most this far above its resting height


class Sweep(Task):
    name = "sweep"
    keypoint_names = ("cube", "zone_a", "zone_b")
    grasp_geoms = ("cube_geom",)

    def add_objects(self, spec: mujoco.MjSpec) -> None:
        objects.add_cube(spec, "cube", objects.RED)
        objects.add_patch(spec, "zone_a", objects.BLUE, ZONE_HALF_M)
        objects.add_patch(spec, "zone_b", objects.YELLOW, ZONE_HALF_M)

    def sample(self, rng: np.random.Generator, level: Difficulty):
        nominal = {"cube": (0.5, 0.0), "zone_a": (0.5, -0.19), "zone_b": (0.5, 0.19)}
        poses = sample_layout(rng, nominal, level, mirror_pairs=(ZONES,))
        poses = {k: (x, y, yaw if k == "cube" else 0.0) for k, (x, y, yaw) in poses.items()}
        return int(rng.integers(2)), poses

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
        x, y, yaw = scene.poses["cube"]
        set_free_pose(model, data, "cube_joint", np.array([x, y, C.CUBE_HALF_M]), yaw)
        for zone in ZONES:
            zx, zy, _ = scene.poses[zone]
            set_static_pose(model, zone, np.array([zx, zy, objects.PATCH_HALF_THICKNESS_M]), 0.0)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        cube = data.site("cube").xpos
        zone = data.site(ZONES[scene.target]).xpos
        inside = np.all(np.abs(cube[:2] - zone[:2]) < ZONE_HALF_M)
        return bool(inside and cube[2] < C.CUBE_HALF_M + RESTING_TOLERANCE_M)

    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        zone = np.array(scene.poses[ZONES[scene.target]][:2])
        return [Replan(lambda arm: self._stroke(arm, zone, MAX_STROKES)), GoHome()]

    def _stroke(self, arm, zone: np.ndarray, strokes_left: int) -> list:
        """One straight push along the cube face normal closest to the zone direction, then plan the next."""
        cube = arm.data.site("cube").xpos[:2].copy()
        to_go = zone - cube
        if np.linalg.norm(to_go) < DONE_M or strokes_left == 0:
            return []
        rot = arm.data.site("cube").xmat.reshape(3, 3)
        cube_yaw = math.atan2(rot[1, 0], rot[0, 0])
        normals = [np.array([math.cos(cube_yaw + k * math.pi / 2), math.sin(cube_yaw + k * math.pi / 2)])
                   for k in range(4)]
        normal = max(normals, key=lambda n: float(n @ to_go))
        length = float(normal @ to_go)
        # The TCP's x axis at yaw psi is (cos psi, sin psi): lay the fingers' broad side on the face.
        yaw = nearest_equivalent_yaw(math.atan2(normal[1], normal[0]), math.pi)
        standoff = C.CUBE_HALF_M + PUSHER_HALF_M
        start = cube - normal * (standoff + APPROACH_GAP_M)
        end = cube + normal * (length - standoff)
        back = end - normal * RETREAT_M
        return [
            Move(((*start, HOVER_Z_M), (*start, PUSH_Z_M)), yaw, gripper=0.0, speed_m_s=PUSH_SPEED_M_S),
            Move(((*end, PUSH_Z_M),), yaw, gripper=0.0, speed_m_s=PUSH_SPEED_M_S),
            Move(((*back, PUSH_Z_M), (*back, HOVER_Z_M)), yaw, gripper=0.0),
            Replan(lambda now: self._stroke(now, zone, strokes_left - 1)),
        ]
