"""Builders for the tabletop objects the tasks share (cubes, plates, zones, markers). Sizes in metres."""

from __future__ import annotations

import mujoco

from hypergoal.sim_bridge import constants as C

RED = [0.85, 0.15, 0.12, 1.0]
GREEN = [0.15, 0.7, 0.2, 1.0]
BLUE = [0.15, 0.35, 0.85, 1.0]
YELLOW = [0.95, 0.8, 0.1, 1.0]
WHITE = [0.92, 0.92, 0.92, 1.0]
PURPLE = [0.55, 0.2, 0.75, 1.0]
CYAN = [0.1, 0.75, 0.8, 1.0]

PATCH_HALF_THICKNESS_M = 0.0005  # a flat zone marker: 1 mm thin, lying on the table


def add_cube(spec: mujoco.MjSpec, name: str, rgba: list[float]) -> None:
    """A free 4 cm cube; its joint is ``<name>_joint`` and a site ``<name>`` marks its centre."""
    body = spec.worldbody.add_body(name=name, pos=[0.5, 0.0, C.CUBE_HALF_M])
    body.add_freejoint(name=f"{name}_joint")
    body.add_geom(name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[C.CUBE_HALF_M] * 3, rgba=rgba,
                  mass=0.05, friction=[C.CUBE_FRICTION, 0.005, 0.0001], condim=4)
    body.add_site(name=name, size=[C.SITE_RADIUS_M, 0, 0], group=4)


def add_disc(spec: mujoco.MjSpec, name: str, rgba: list[float], radius_m: float, half_height_m: float) -> None:
    """A static disc lying on the table that the arm and the cubes collide with (a plate)."""
    body = spec.worldbody.add_body(name=name, pos=[0.5, 0.0, half_height_m])
    body.add_geom(name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius_m, half_height_m, 0],
                  rgba=rgba, contype=1, conaffinity=1)
    body.add_site(name=name, size=[C.SITE_RADIUS_M, 0, 0], group=4)


def add_patch(spec: mujoco.MjSpec, name: str, rgba: list[float], half_size_m: float) -> None:
    """A flat square marker on the table that nothing collides with (a sweep zone)."""
    body = spec.worldbody.add_body(name=name, pos=[0.5, 0.0, PATCH_HALF_THICKNESS_M])
    body.add_geom(name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_BOX,
                  size=[half_size_m, half_size_m, PATCH_HALF_THICKNESS_M],
                  rgba=rgba, contype=0, conaffinity=0)
    body.add_site(name=name, size=[C.SITE_RADIUS_M, 0, 0], group=4)


def add_marker(spec: mujoco.MjSpec, name: str, rgba: list[float], radius_m: float) -> None:
    """A floating sphere that nothing collides with (a reach target)."""
    body = spec.worldbody.add_body(name=name, pos=[0.5, 0.0, 0.15])
    body.add_geom(name=f"{name}_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius_m, 0, 0], rgba=rgba,
                  contype=0, conaffinity=0)
    body.add_site(name=name, size=[C.SITE_RADIUS_M, 0, 0], group=4)
