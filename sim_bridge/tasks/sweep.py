"""sweep: push the cube with the closed gripper into one of two marked zones; the goal image shows which."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge.expert import GoHome, Move, Replan, Servo, nearest_equivalent_yaw
from hypergoal.sim_bridge.tasks import objects
from hypergoal.sim_bridge.tasks.base import Difficulty, Scene, Task, sample_layout, set_free_pose, set_static_pose

ZONE_HALF_M = 0.05
ZONES = ("zone_a", "zone_b")
HOVER_Z_M = 0.12
PUSH_Z_M = C.CUBE_HALF_M + 0.004
PUSHER_HALF_M = 0.026     # closed fingers reach this far from the TCP along the closing axis
APPROACH_GAP_M = 0.035    # free space between pusher and cube before the push starts
OVERSHOOT_M = 0.01        # push the cube centre this far past the zone centre
PRESS_M = 0.015           # the pusher aims this far into the cube, so it keeps pushing
PUSH_SPEED_M_S = 0.12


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
            set_static_pose(model, zone, np.array([zx, zy, 0.0005]), 0.0)

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        cube = data.site("cube").xpos
        zone = data.site(ZONES[scene.target]).xpos
        inside = np.all(np.abs(cube[:2] - zone[:2]) < ZONE_HALF_M)
        return bool(inside and cube[2] < C.CUBE_HALF_M + 0.005)

    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        cube = np.array(scene.poses["cube"][:2])
        zone = np.array(scene.poses[ZONES[scene.target]][:2])
        push_dir = (zone - cube) / np.linalg.norm(zone - cube)
        # The closing axis of the TCP at yaw psi is (sin psi, -cos psi): align it with the push direction.
        yaw = nearest_equivalent_yaw(math.atan2(-push_dir[0], push_dir[1]), math.pi)
        standoff = C.CUBE_HALF_M + PUSHER_HALF_M
        start = cube - push_dir * (standoff + APPROACH_GAP_M)
        aim = zone + push_dir * OVERSHOOT_M

        def pusher_target(arm) -> np.ndarray:
            # Stay behind the cube on the line from the cube to the aim point, pressed into it: the cube moves on.
            now = arm.data.site("cube").xpos[:2]
            toward = (aim - now) / max(np.linalg.norm(aim - now), 1e-6)
            return np.array([*(now - toward * (standoff - PRESS_M)), PUSH_Z_M])

        def arrived(arm) -> bool:
            return float(np.dot(arm.data.site("cube").xpos[:2] - aim, push_dir)) > -0.002

        def retreat(arm) -> list:
            back = arm.tcp_pos_m()[:2] - push_dir * 0.03
            return [Move(((*back, PUSH_Z_M + 0.01), (*back, HOVER_Z_M)), yaw, gripper=0.0)]

        return [
            Move(((*start, HOVER_Z_M), (*start, PUSH_Z_M)), yaw, gripper=0.0),
            Servo(pusher_target, arrived, yaw, gripper=0.0, speed_m_s=PUSH_SPEED_M_S, max_ticks=120),
            Replan(retreat),
            GoHome(),
        ]
