"""Scene randomisation per episode (``config/randomize.yaml``): lights, table texture and colour, camera pose.

:func:`draw` turns a level and a random generator into a :class:`SceneDraw`, a plain record of every drawn value;
:func:`apply` sets it on a compiled model and :func:`restore` puts back what :func:`apply` replaced. Nothing else
changes: the colours and materials of the objects that carry a goal's meaning (plates, cubes, zones, drawers, their
handles) stay what the task says, and so does the physics. An episode's draw comes from
:func:`episode_rng` ``(seed)``, a stream of its own, so the same seed gives the same layout with or without
randomisation.
"""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass

import mujoco
import numpy as np

from hypergoal.config import RandomizeLevel, load_randomize_config
from hypergoal.errors import UsageError
from hypergoal.goal_scene import SceneDraw
from hypergoal.schema import to_plain
from hypergoal.sim_bridge import constants as C

#: second seed component of the randomisation stream, so it is independent of the scene drawn from ``seed`` and
#: of the camera perturbation's and the expert's streams
RANDOMIZE_RNG_STREAM = 15485863
#: the lights :func:`apply` turns and scales (``sim_bridge/scene.py``)
LIGHTS = ("key", "fill")
TABLE_GEOM = "table"

__all__ = ["SceneDraw", "apply", "draw", "episode_draw", "episode_rng", "level_names", "load_level", "restore",
           "to_json"]


@functools.lru_cache(maxsize=1)
def _levels() -> dict[str, RandomizeLevel]:
    return load_randomize_config().levels


def level_names() -> tuple[str, ...]:
    """The levels of ``config/randomize.yaml`` (``none``, ``standard``, ``strong``)."""
    return tuple(_levels())


def load_level(name: str) -> RandomizeLevel:
    """Level ``name`` of ``config/randomize.yaml``, or a UsageError (exit 2) that lists the levels."""
    levels = _levels()
    if name not in levels:
        raise UsageError(f"unknown randomisation level {name!r}; levels are: {', '.join(levels)}.")
    return levels[name]


def episode_rng(seed: int) -> np.random.Generator:
    """The random generator of episode ``seed``'s draw."""
    return np.random.default_rng([seed, RANDOMIZE_RNG_STREAM])


def draw(level: str, rng: np.random.Generator) -> SceneDraw:
    """Draw one episode's scene at ``level`` (a name of ``config/randomize.yaml``). Every value is drawn, in a
    fixed order, at every level (a zero range draws exactly its centre), so the record of one generator state is
    the same whatever the ranges are; ``none`` draws the scene as compiled."""
    ranges = load_level(level)
    light, table, cam = ranges.light, ranges.table, ranges.camera
    yaw = float(rng.uniform(-light.yaw_rad, light.yaw_rad))
    pitch = float(rng.uniform(-light.pitch_rad, light.pitch_rad))
    intensity = float(rng.uniform(*light.intensity_gain))
    headlight = float(rng.uniform(*light.headlight_gain))
    temperature = float(rng.uniform(-light.colour_temperature, light.colour_temperature))
    texture = table.textures[int(rng.integers(len(table.textures)))]
    value = float(rng.uniform(*table.value_gain))
    saturation = float(rng.uniform(*table.saturation_gain))
    cam_offset = rng.uniform(-cam.pos_m, cam.pos_m, 3)
    cam_rotation = rng.uniform(-cam.rot_rad, cam.rot_rad, 3)
    # + 0.0 turns a drawn -0.0 into 0.0, so the JSON record of a zero range reads 0.0
    return SceneDraw(level=level, light_yaw_rad=yaw + 0.0, light_pitch_rad=pitch + 0.0,
                     light_intensity_gain=intensity, headlight_gain=headlight,
                     light_colour_temperature=temperature + 0.0, table_texture=texture, table_value_gain=value,
                     table_saturation_gain=saturation,
                     camera_offset_m=tuple(float(v) + 0.0 for v in cam_offset),
                     camera_rotation_rad=tuple(float(v) + 0.0 for v in cam_rotation))


def to_json(scene_draw: SceneDraw) -> dict:
    """The draw as plain JSON values (what a demo's ``scene_draw`` attribute and goal.json hold)."""
    return to_plain(scene_draw)


@dataclass
class _Compiled:
    """What :func:`apply` replaces on a model, as it was before: per light (pos (3,) [m], dir (3,), diffuse (3,),
    specular (3,)), the headlight's ambient and diffuse (3,), the table's RGBA (4,) and material id, the RGBA (4,)
    of each table material, every camera's pos (N, 3) [m] and quat (N, 4)."""

    lights: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    headlight: tuple[np.ndarray, np.ndarray]
    table: tuple[np.ndarray, int]
    materials: dict[int, np.ndarray]
    cam_pos: np.ndarray
    cam_quat: np.ndarray


#: model -> its values before the draw now applied (no entry: nothing applied)
_APPLIED: weakref.WeakKeyDictionary[mujoco.MjModel, _Compiled] = weakref.WeakKeyDictionary()


def _snapshot(model: mujoco.MjModel) -> _Compiled:
    lights = {}
    for name in LIGHTS:
        i = model.light(name).id
        lights[i] = (model.light_pos[i].copy(), model.light_dir[i].copy(), model.light_diffuse[i].copy(),
                     model.light_specular[i].copy())
    table = model.geom(TABLE_GEOM).id
    return _Compiled(lights=lights, headlight=(model.vis.headlight.ambient.copy(),
                                               model.vis.headlight.diffuse.copy()),
                     table=(model.geom_rgba[table].copy(), int(model.geom_matid[table])),
                     materials={i: model.mat_rgba[i].copy() for i in range(model.nmat)
                                if model.material(i).name.startswith(f"{TABLE_GEOM}_")},
                     cam_pos=model.cam_pos.copy(), cam_quat=model.cam_quat.copy())


def _light_rotation(yaw_rad: float, pitch_rad: float) -> np.ndarray:
    """(3, 3): a turn by ``pitch_rad`` about the world y axis, then by ``yaw_rad`` about the world z axis."""
    cy, sy, cp, sp = np.cos(yaw_rad), np.sin(yaw_rad), np.cos(pitch_rad), np.sin(pitch_rad)
    yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    pitch = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return yaw @ pitch


def light_rgb_gain(colour_temperature: float) -> np.ndarray:
    """(3,): the gain on a light's red, green and blue at ``colour_temperature`` t: (1 + t, 1, 1 - t)."""
    return np.array([1.0 + colour_temperature, 1.0, 1.0 - colour_temperature])


def table_rgb(rgb: np.ndarray, value_gain: float, saturation_gain: float) -> np.ndarray:
    """(3,) in [0, 1]: colour ``rgb`` (3,) with its spread about its grey (the channels' mean) scaled by
    ``saturation_gain``, then all of it by ``value_gain``; exactly ``rgb`` at gains 1."""
    grey = rgb.mean()
    return np.clip((rgb * saturation_gain + grey * (1.0 - saturation_gain)) * value_gain, 0.0, 1.0)


def apply(model: mujoco.MjModel, scene_draw: SceneDraw) -> None:
    """Set ``scene_draw`` on ``model``: the key and fill lights turned (position and direction, about the table
    centre) and their diffuse and specular scaled (intensity and colour temperature), the headlight scaled, the table's texture material (one of
    ``sim_bridge/scene.py``'s ``table_<name>``) and colour (:func:`table_rgb` of its compiled colour),
    every camera offset and turned from the pose it has now. A draw applied before is restored first, so draws
    never add up. Geometry, physics and every other geom's colour and material are left alone."""
    restore(model)
    home = _snapshot(model)
    d = scene_draw
    rgb = light_rgb_gain(d.light_colour_temperature)
    rot = _light_rotation(d.light_yaw_rad, d.light_pitch_rad)
    pivot = np.array([*C.TABLE_CENTER_M, 0.0])
    for i, (pos, direction, diffuse, specular) in home.lights.items():
        # pos + (R - I)(pos - pivot): exactly pos when R is the identity
        model.light_pos[i] = pos + (rot - np.eye(3)) @ (pos - pivot)
        model.light_dir[i] = rot @ direction
        model.light_diffuse[i] = diffuse * d.light_intensity_gain * rgb
        model.light_specular[i] = specular * rgb
    ambient, diffuse = home.headlight
    model.vis.headlight.ambient = ambient * d.headlight_gain * rgb
    model.vis.headlight.diffuse = diffuse * d.headlight_gain * rgb
    table = model.geom(TABLE_GEOM).id
    table_rgba = home.table[0].copy()
    table_rgba[:3] = table_rgb(table_rgba[:3], d.table_value_gain, d.table_saturation_gain)
    if d.table_texture == "plain":
        model.geom_matid[table] = -1
    else:
        material = model.material(f"table_{d.table_texture}").id
        model.geom_matid[table] = material
        model.mat_rgba[material] = table_rgba
    model.geom_rgba[table] = table_rgba
    angle = float(np.linalg.norm(d.camera_rotation_rad))
    dquat = np.array([1.0, 0.0, 0.0, 0.0])
    if angle > 0:
        mujoco.mju_axisAngle2Quat(dquat, np.asarray(d.camera_rotation_rad) / angle, angle)
    for cam in range(model.ncam):
        model.cam_pos[cam] = home.cam_pos[cam] + np.asarray(d.camera_offset_m)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, dquat, home.cam_quat[cam])
        model.cam_quat[cam] = quat
    _APPLIED[model] = home


def restore(model: mujoco.MjModel) -> None:
    """Put back what the last :func:`apply` on ``model`` replaced (nothing when none is applied)."""
    home = _APPLIED.pop(model, None)
    if home is None:
        return
    for i, (pos, direction, diffuse, specular) in home.lights.items():
        model.light_pos[i], model.light_dir[i] = pos, direction
        model.light_diffuse[i], model.light_specular[i] = diffuse, specular
    model.vis.headlight.ambient, model.vis.headlight.diffuse = home.headlight
    table = model.geom(TABLE_GEOM).id
    model.geom_rgba[table], model.geom_matid[table] = home.table
    for i, rgba in home.materials.items():
        model.mat_rgba[i] = rgba
    model.cam_pos[:], model.cam_quat[:] = home.cam_pos, home.cam_quat


def episode_draw(level: str, seed: int) -> SceneDraw:
    """Episode ``seed``'s draw at ``level``."""
    return draw(level, episode_rng(seed))
