"""drawer: pull one of two drawers open by its handle; the goal image shows which drawer is open."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge.expert import GoHome, Grip, Move, nearest_equivalent_yaw
from hypergoal.sim_bridge.tasks import objects
from hypergoal.sim_bridge.tasks.base import Difficulty, Scene, Task, sample_layout, set_static_pose

DEPTH_M, WIDTH_M, HEIGHT_M, WALL_M = 0.20, 0.40, 0.09, 0.008
DRAWER_Z_M = 0.045          # drawer and handle centre height above the table
HANDLE_STANDOFF_M = 0.05    # handle axis in front of the drawer face
HANDLE_RADIUS_M = 0.008
CABINET_X_M = 0.66         # nominal distance of the cabinet centre from the robot base
DRAWER_TRAVEL_M = 0.16
PULL_M = 0.145              # of the drawer's DRAWER_TRAVEL_M
OPEN_M, CLOSED_M = 0.08, 0.03
HOVER_ABOVE_M = 0.12
APPROACH_OPENING = 0.6      # partly open, so the fingers straddle the handle and miss the drawer face
APPROACH_FRONT_M = 0.03     # come down in front of the handle (robot side), clear of the drawer face
APPROACH_LOW_M = 0.02       # ... to this height above it, then slide onto it
PULL_SPEED_M_S = 0.12
BACK_OFF_M = 0.015          # after letting go, move the open fingers off the handle before lifting
DRAWERS = ("drawer_a", "drawer_b")
HOUSING_RGBA = [0.55, 0.4, 0.3, 1.0]


def _add_cabinet(spec: mujoco.MjSpec) -> None:
    cab = spec.worldbody.add_body(name="cabinet", pos=[CABINET_X_M, 0.0, 0.0])
    box = mujoco.mjtGeom.mjGEOM_BOX
    # Housing collides with the arm (conaffinity 1) but not with the drawers (contype 2).
    walls = {
        "top": ([0, 0, HEIGHT_M - WALL_M / 2], [DEPTH_M / 2, WIDTH_M / 2, WALL_M / 2]),
        "back": ([DEPTH_M / 2 - WALL_M / 2, 0, HEIGHT_M / 2], [WALL_M / 2, WIDTH_M / 2, HEIGHT_M / 2]),
        "left": ([0, -WIDTH_M / 2 + WALL_M / 2, HEIGHT_M / 2], [DEPTH_M / 2, WALL_M / 2, HEIGHT_M / 2]),
        "right": ([0, WIDTH_M / 2 - WALL_M / 2, HEIGHT_M / 2], [DEPTH_M / 2, WALL_M / 2, HEIGHT_M / 2]),
        "divider": ([0, 0, HEIGHT_M / 2], [DEPTH_M / 2, WALL_M / 2, HEIGHT_M / 2]),
    }
    for name, (pos, size) in walls.items():
        cab.add_geom(name=f"cabinet_{name}", type=box, pos=pos, size=size, rgba=HOUSING_RGBA,
                     contype=2, conaffinity=1)
    inner_half_w = WIDTH_M / 4 - WALL_M
    for name, side, rgba in (("drawer_a", -1, objects.BLUE), ("drawer_b", 1, objects.YELLOW)):
        drawer = cab.add_body(name=name, pos=[0, side * WIDTH_M / 4, DRAWER_Z_M])
        drawer.add_joint(name=f"{name}_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[-1, 0, 0],
                         range=[0, DRAWER_TRAVEL_M], damping=3.0, frictionloss=0.3, armature=0.05)
        face_x = -DEPTH_M / 2
        drawer.add_geom(name=f"{name}_face", type=box, pos=[face_x, 0, 0], size=[0.006, inner_half_w, 0.034],
                        rgba=rgba, contype=2, conaffinity=1, mass=0.3)
        drawer.add_geom(name=f"{name}_tray", type=box, pos=[0, 0, -0.03],
                        size=[DEPTH_M / 2 - 0.01, inner_half_w, 0.004],
                        rgba=rgba, contype=2, conaffinity=1, mass=0.2)
        hx = face_x - HANDLE_STANDOFF_M
        drawer.add_geom(name=f"{name}_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[HANDLE_RADIUS_M, 0, 0],
                        fromto=[hx, -0.045, 0, hx, 0.045, 0], rgba=objects.WHITE, contype=2, conaffinity=1,
                        mass=0.02, friction=[1.5, 0.005, 0.0001], condim=4)
        for sy in (-0.04, 0.04):
            drawer.add_geom(type=box, pos=[face_x - HANDLE_STANDOFF_M / 2, sy, 0],
                            size=[HANDLE_STANDOFF_M / 2, 0.004, 0.004], rgba=objects.WHITE, contype=0,
                            conaffinity=0, mass=0.005)
        drawer.add_site(name=f"{name}_handle", pos=[hx, 0, 0], size=[C.SITE_RADIUS_M, 0, 0], group=4)


class Drawer(Task):
    name = "drawer"
    keypoint_names = ("drawer_a_handle", "drawer_b_handle")
    grasp_geoms = ("drawer_a_handle", "drawer_b_handle")

    def add_objects(self, spec: mujoco.MjSpec) -> None:
        _add_cabinet(spec)

    def sample(self, rng: np.random.Generator, level: Difficulty):
        poses = sample_layout(rng, {"cabinet": (CABINET_X_M, 0.0)}, level)
        x, y, yaw = poses["cabinet"]
        return int(rng.integers(2)), {"cabinet": (x, y, 0.5 * yaw)}  # the cabinet turns half the yaw jitter

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
        x, y, yaw = scene.poses["cabinet"]
        set_static_pose(model, "cabinet", np.array([x, y, 0.0]), yaw)
        for name in DRAWERS:
            jnt = model.joint(f"{name}_slide")
            data.qpos[jnt.qposadr[0]] = 0.0
            data.qvel[jnt.dofadr[0]] = 0.0

    def opening_m(self, data: mujoco.MjData) -> np.ndarray:
        """How far each drawer is pulled out, shape (2,) [m]."""
        return np.array([data.joint(f"{name}_slide").qpos[0] for name in DRAWERS])

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        opening = self.opening_m(data)
        return bool(opening[scene.target] > OPEN_M and opening[1 - scene.target] < CLOSED_M)

    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        _, _, cab_yaw = scene.poses["cabinet"]
        handle = data.site(f"{DRAWERS[scene.target]}_handle").xpos.copy()
        pull_dir = -np.array([math.cos(cab_yaw), math.sin(cab_yaw), 0.0])
        yaw = nearest_equivalent_yaw(cab_yaw + math.pi / 2, math.pi)
        pulled = handle + pull_dir * PULL_M
        up = np.array([0.0, 0.0, HOVER_ABOVE_M])
        front = handle + pull_dir * APPROACH_FRONT_M
        backed = pulled + pull_dir * BACK_OFF_M
        return [
            Move((tuple(front + up), tuple(front + [0, 0, APPROACH_LOW_M]), tuple(handle)), yaw,
                 gripper=APPROACH_OPENING),
            Grip(0.0),
            Move((tuple(pulled),), yaw, gripper=0.0, speed_m_s=PULL_SPEED_M_S),
            Grip(1.0),
            Move((tuple(backed), tuple(backed + up)), yaw, gripper=1.0),
            GoHome(),
        ]
