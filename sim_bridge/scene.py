"""Builds the tabletop model in code: the Panda from gymnasium-robotics, a table, light, camera, task objects.

The Panda MJCF is loaded from the installed package (never copied). By default its visual meshes are replaced by
the low-poly collision meshes, so rendering 128x128 frames on a CPU stays fast.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from hypergoal.config import TABLE_TEXTURES, SimConfig
from hypergoal.sim_bridge import constants as C

#: the table's colour as compiled (RGBA, 0-1)
TABLE_RGBA = (0.62, 0.52, 0.4, 1.0)
#: the table's procedural textures, compiled into every scene as materials ``table_<name>`` and left unused until
#: ``sim_bridge/randomize.py`` puts one on the table; the table's RGBA tints them. name -> (texture attributes,
#: texture repeats over the table top)
TABLE_TEXTURE_SPECS: dict[str, tuple[dict, tuple[float, float]]] = {
    "mottled": ({"builtin": mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, "rgb1": [1, 1, 1], "rgb2": [0.86, 0.86, 0.86],
                 "width": 64, "height": 64}, (4, 4)),
    "speckle": ({"builtin": mujoco.mjtBuiltin.mjBUILTIN_FLAT, "rgb1": [1, 1, 1], "rgb2": [1, 1, 1],
                 "mark": mujoco.mjtMark.mjMARK_RANDOM, "random": 0.05, "markrgb": [0.6, 0.6, 0.6],
                 "width": 128, "height": 128}, (4, 4)),
    "grid": ({"builtin": mujoco.mjtBuiltin.mjBUILTIN_FLAT, "rgb1": [1, 1, 1], "rgb2": [1, 1, 1],
              "mark": mujoco.mjtMark.mjMARK_EDGE, "markrgb": [0.7, 0.7, 0.7], "width": 64, "height": 64}, (4, 4)),
    "checker": ({"builtin": mujoco.mjtBuiltin.mjBUILTIN_CHECKER, "rgb1": [1, 1, 1], "rgb2": [0.82, 0.82, 0.82],
                 "width": 64, "height": 64}, (4, 4)),
}
assert set(TABLE_TEXTURE_SPECS) | {"plain"} == set(TABLE_TEXTURES), "config.TABLE_TEXTURES names the textures built"

_ROBOT_XML = """
<mujoco model="hypergoal_tabletop">
  <include file="{d}/assets.xml"/>
  <worldbody><body name="robot_base"><include file="{d}/chain.xml"/></body></worldbody>
  <include file="{d}/actuator.xml"/>
</mujoco>
"""


def _load_robot_spec(low_poly: bool) -> mujoco.MjSpec:
    """The Panda from the installed package, gravity-compensated, with the ``tcp`` site added to link7."""
    folder = C.franka_assets_dir()
    spec = mujoco.MjSpec.from_string(_ROBOT_XML.format(d=folder))
    # assets.xml sets meshdir relative to its own parent; point each mesh at its file instead.
    spec.meshdir = ""
    for mesh in spec.meshes:
        kind, name = mesh.file.split("/")[-2:]
        mesh.file = str(folder / "meshes" / kind / name)
    if low_poly:
        for geom in spec.geoms:
            if geom.meshname.endswith("_viz"):
                geom.meshname = geom.meshname.replace("_viz", "_col")
        for mesh in list(spec.meshes):
            if mesh.name.endswith("_viz"):
                spec.delete(mesh)
    for body in spec.bodies:
        if body.name.startswith(C.ROBOT_BODY_PREFIX):
            body.gravcomp = 1.0
    # Turned -45 degrees about link7's z (quaternion half-angle -pi/8): the same frame as the model's end_effector
    # site, so the fingers close along the TCP's y axis.
    half_angle = -np.pi / 8
    spec.body(C.TCP_BODY).add_site(name=C.TCP_SITE, pos=[0, 0, C.TCP_OFFSET_M], size=[0.005, 0, 0],
                                   quat=[np.cos(half_angle), 0, 0, np.sin(half_angle)], group=4)
    return spec


def _add_stage(spec: mujoco.MjSpec, cfg: SimConfig) -> None:
    """Physics options, rendering quality, floor, table (and its unused texture materials), lights and the front
    camera."""
    spec.option.timestep = cfg.sim_dt_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.quality.shadowsize = cfg.shadow_size_px
    spec.visual.quality.offsamples = cfg.offscreen_samples
    spec.visual.global_.offwidth = cfg.camera.width_px
    spec.visual.global_.offheight = cfg.camera.height_px
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
    world = spec.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1],
                   pos=[0, 0, -2 * C.TABLE_HALF_THICKNESS_M],  # under the table, visual only
                   rgba=[0.25, 0.27, 0.3, 1], contype=0, conaffinity=0)
    cx, cy = C.TABLE_CENTER_M
    hx, hy = C.TABLE_HALF_SIZE_M
    ht = C.TABLE_HALF_THICKNESS_M
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, ht], pos=[cx, cy, -ht],
                   rgba=list(TABLE_RGBA), friction=[C.TABLE_FRICTION, 0.005, 0.0001])
    for name, (texture, repeat) in TABLE_TEXTURE_SPECS.items():
        spec.add_texture(name=f"table_{name}", type=mujoco.mjtTexture.mjTEXTURE_2D, **texture)
        material = spec.add_material(name=f"table_{name}", texrepeat=list(repeat), rgba=list(TABLE_RGBA))
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"table_{name}"
    world.add_light(name="key", pos=[0.9, -0.6, 1.8], dir=[-0.3, 0.35, -1], castshadow=True,
                    diffuse=[0.6, 0.6, 0.6], specular=[0.1, 0.1, 0.1])
    world.add_light(name="fill", pos=[0.9, 0.8, 1.5], dir=[-0.3, -0.4, -1], castshadow=False,
                    diffuse=[0.3, 0.3, 0.3], specular=[0, 0, 0])
    cam = cfg.camera
    world.add_camera(name=cam.name, pos=list(cam.pos_m), fovy=cam.fovy_deg, mode=mujoco.mjtCamLight.mjCAMLIGHT_FIXED,
                     quat=list(lookat_quat(np.array(cam.pos_m), np.array(cam.lookat_m))))


def lookat_quat(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z), shape (4,), of a MuJoCo camera at ``eye`` (3,) [m] looking at ``target`` (3,) [m]
    with world z up."""
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rot = np.stack([right, up, -forward], axis=1)  # camera x, y, z axes as columns (camera looks along -z)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.flatten())
    return quat


def build_model(cfg: SimConfig, add_objects: Callable[[mujoco.MjSpec], None], *,
                low_poly: bool = True) -> mujoco.MjModel:
    """Compile the tabletop with the objects that ``add_objects`` puts into the spec's world body.

    ``low_poly=False`` keeps the package's detailed visual meshes (the rendering benchmark's baseline).
    """
    spec = _load_robot_spec(low_poly)
    _add_stage(spec, cfg)
    add_objects(spec)
    return spec.compile()
