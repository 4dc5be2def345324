"""tabletop: one scene holding the objects of the four tasks, and a goal drawn from a mixture of them.

Two cubes (red ``cube_a``, green ``cube_b``), two plates (blue ``plate_a``, yellow ``plate_b``), two flat zones
(purple ``zone_a``, cyan ``zone_b``) and the drawer task's two-drawer cabinet (``drawer_a`` blue, ``drawer_b``
yellow). Each seed draws one goal (:data:`GOALS`): put cube X on plate Y, stack X on Y, sweep X into zone Z or open
drawer D; the goal image alone tells which. Kinds are drawn with the weights of ``config/tasks.yaml``
(``tabletop.goal_mixture``), then the goal's arguments uniformly.

Layout (robot base at the origin, x away from it, toward the camera): the cubes side by side in the near row with
a plate on either side, the zones in front of the cabinet (they are flat, so the drawers slide over them), the
cabinet at the back. The cubes and plates are kept clear of the drawers' sweep, the zones short of the handles.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import mujoco
import numpy as np

from hypergoal.config import load_tasks_config
from hypergoal.errors import ConfigError
from hypergoal.sim_bridge import constants as C
from hypergoal.sim_bridge.expert import GoHome, Grip, Move, nearest_equivalent_yaw, pick, place_in_hand
from hypergoal.sim_bridge.tasks import drawer as drawer_task
from hypergoal.sim_bridge.tasks import objects, pick_place, stack, sweep
from hypergoal.sim_bridge.tasks.tabletop_push import Obstacle, PusherGeometry, SweepRoute, sweep_strokes
from hypergoal.sim_bridge.tasks.base import (MAX_LAYOUT_DRAWS, Difficulty, Scene, Task, sample_layout, set_free_pose,
                                             set_static_pose)

CUBES = ("cube_a", "cube_b")
PLATES = pick_place.PLATES
ZONES = sweep.ZONES
DRAWERS = drawer_task.DRAWERS
GOAL_KINDS = ("pick_place", "stack", "sweep", "drawer")

#: every goal of the mixture: kind and arguments (object names); a scene's ``target`` indexes this tuple
GOALS: tuple[dict[str, str], ...] = (
    *({"kind": "pick_place", "cube": c, "plate": p} for c in CUBES for p in PLATES),
    *({"kind": "stack", "top": t, "bottom": b} for t in CUBES for b in CUBES if t != b),
    *({"kind": "sweep", "cube": c, "zone": z} for c in CUBES for z in ZONES),
    *({"kind": "drawer", "drawer": d} for d in DRAWERS),
)

#: nominal (x, y) [m] of every object; the cabinet's is its centre
NOMINAL_M = {
    "plate_a": (0.42, -0.25), "plate_b": (0.42, 0.25),
    "cube_a": (0.44, -0.08), "cube_b": (0.44, 0.08),
    "zone_a": (0.58, -0.10), "zone_b": (0.58, 0.10),
    "cabinet": (0.86, 0.0),
}
#: the cabinet moves and turns by this fraction of the difficulty's jitter (it is large and near the arm's reach)
CABINET_JITTER_SCALE = 0.5
#: free space [m] kept between a cube or plate and the region an open drawer and the hand pulling it sweep
DRAWER_CLEARANCE_M = 0.015
#: free space [m] between a zone's far edge and the drawer handles, so a cube pushed into it stays off them
HANDLE_CLEARANCE_M = 0.04
#: each drawer handle stays this close to the robot base [m] (in the table plane): a d2 cabinet moved out and
#: turned can put a handle 0.80 m out, where the drawer expert's pull fails
MAX_HANDLE_REACH_M = 0.78
#: every object centre stays within this |y| [m], inside the front camera's view
MAX_ABS_Y_M = 0.34

#: obstacles of a push, as radii [m] around their centres that the pushed cube's path keeps clear of
PUSH_AROUND_CUBE_M = 0.075
PUSH_AROUND_PLATE_M = pick_place.PLATE_RADIUS_M + 0.04
PUSH_AROUND_HANDLE_M = 0.08
#: ... and the radii the pusher's way down and to the cube keeps [m]: the pusher reaches ~3.2 cm from the TCP, a
#: cube's corner 2.8 cm from its centre, a handle is 0.8 cm thick; the pusher passes over the plates
PUSHER_AROUND_CUBE_M = 0.065
PUSHER_AROUND_HANDLE_M = 0.045

#: the tabletop pushes 4 mm higher than sweep: the fingers, which reach 15 mm below the TCP, then pass over the
#: plates (1 cm high)
PUSH_Z_M = sweep.PUSH_Z_M + 0.004
#: travel height between strokes [m]: lower than sweep's, for time (strokes are short, never over a handle)
PUSH_HOVER_Z_M = 0.08
PUSH = PusherGeometry(hover_z_m=PUSH_HOVER_Z_M, push_z_m=PUSH_Z_M,
                      standoff_m=C.CUBE_HALF_M + sweep.PUSHER_HALF_M, approach_gap_m=sweep.APPROACH_GAP_M,
                      retreat_m=sweep.RETREAT_M, speed_m_s=sweep.PUSH_SPEED_M_S)

#: the drawer expert holds the hand this long in front of the handle before sliding onto it [s] (:func:`drawer_plan`)
DRAWER_SETTLE_S = 0.4

#: success: a cube left alone (not the goal's) stays this close to where it started [m]
UNDISTURBED_M = 0.03


@functools.lru_cache(maxsize=1)
def goal_mixture() -> dict[str, float]:
    """Goal kind -> probability, from ``config/tasks.yaml`` (``tabletop.goal_mixture``), normalised; read once per
    process."""
    weights = load_tasks_config().tabletop.goal_mixture
    total = sum(weights.values())
    return {kind: weights.get(kind, 0.0) / total for kind in GOAL_KINDS}


def draw_goal(rng: np.random.Generator) -> int:
    """Index into :data:`GOALS`: a kind drawn with the mixture's weights, then one of its goals uniformly."""
    mixture = dict(goal_mixture())
    kind = GOAL_KINDS[int(rng.choice(len(GOAL_KINDS), p=[mixture[k] for k in GOAL_KINDS]))]
    of_kind = [i for i, g in enumerate(GOALS) if g["kind"] == kind]
    return of_kind[int(rng.integers(len(of_kind)))]


def _cabinet_frame(pose: tuple[float, float, float], point: np.ndarray) -> np.ndarray:
    """``point`` (2,) world [m] in the cabinet's frame (x toward its back, y along its width)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    d = point - np.array([x, y])
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def layout_ok(poses: dict[str, tuple[float, float, float]]) -> bool:
    """Whether the cubes and plates are clear of the drawers' sweep, the zones short of the handles and the handles
    within ``MAX_HANDLE_REACH_M`` of the robot base."""
    cab = poses["cabinet"]
    front_x = -drawer_task.DEPTH_M / 2
    handle_x = front_x - drawer_task.HANDLE_STANDOFF_M
    swept_x = handle_x - drawer_task.PULL_M - drawer_task.BACK_OFF_M
    half_w = drawer_task.WIDTH_M / 2
    for name, radius in (("cube_a", C.CUBE_HALF_M * math.sqrt(2)), ("cube_b", C.CUBE_HALF_M * math.sqrt(2)),
                         ("plate_a", pick_place.PLATE_RADIUS_M), ("plate_b", pick_place.PLATE_RADIUS_M)):
        lx, ly = _cabinet_frame(cab, np.array(poses[name][:2]))
        margin = radius + DRAWER_CLEARANCE_M
        if lx > swept_x - margin and abs(ly) < half_w + margin:
            return False
    for name in ZONES:
        lx, ly = _cabinet_frame(cab, np.array(poses[name][:2]))
        if lx > handle_x - sweep.ZONE_HALF_M - HANDLE_CLEARANCE_M:
            return False
    x, y, yaw = cab
    for side in (-1, 1):  # each handle's centre within the arm's reach
        hx = x + math.cos(yaw) * handle_x - math.sin(yaw) * side * half_w / 2
        hy = y + math.sin(yaw) * handle_x + math.cos(yaw) * side * half_w / 2
        if math.hypot(hx, hy) > MAX_HANDLE_REACH_M:
            return False
    return all(abs(p[1]) <= MAX_ABS_Y_M for p in poses.values())


class Tabletop(Task):
    name = "tabletop"
    keypoint_names = (*CUBES, *PLATES, *ZONES, "drawer_a_handle", "drawer_b_handle")
    grasp_geoms = ("cube_a_geom", "cube_b_geom", "drawer_a_handle", "drawer_b_handle")

    def __init__(self) -> None:
        self._drawer = drawer_task.Drawer()

    def add_objects(self, spec: mujoco.MjSpec) -> None:
        objects.add_cube(spec, "cube_a", objects.RED)
        objects.add_cube(spec, "cube_b", objects.GREEN)
        objects.add_disc(spec, "plate_a", objects.BLUE, pick_place.PLATE_RADIUS_M, pick_place.PLATE_HALF_HEIGHT_M)
        objects.add_disc(spec, "plate_b", objects.YELLOW, pick_place.PLATE_RADIUS_M, pick_place.PLATE_HALF_HEIGHT_M)
        objects.add_patch(spec, "zone_a", objects.PURPLE, sweep.ZONE_HALF_M)
        objects.add_patch(spec, "zone_b", objects.CYAN, sweep.ZONE_HALF_M)
        self._drawer.add_objects(spec)

    def sample(self, rng: np.random.Generator, level: Difficulty):
        target = draw_goal(rng)
        for _ in range(MAX_LAYOUT_DRAWS):
            poses = sample_layout(rng, NOMINAL_M, level, mirror_pairs=(CUBES, PLATES, ZONES))
            cx, cy = NOMINAL_M["cabinet"]
            x, y, yaw = poses["cabinet"]
            poses["cabinet"] = (cx + CABINET_JITTER_SCALE * (x - cx), cy + CABINET_JITTER_SCALE * (y - cy),
                                CABINET_JITTER_SCALE * yaw)
            poses = {k: (x, y, yaw if k in CUBES or k == "cabinet" else 0.0) for k, (x, y, yaw) in poses.items()}
            if layout_ok(poses):
                return target, poses
        raise ConfigError(f"could not lay out the tabletop clear of the drawers in {MAX_LAYOUT_DRAWS} draws at "
                          f"{level.name}; lower min_separation_m or the jitter in config/tasks.yaml.")

    def make_scene(self, difficulty: str, seed: int) -> Scene:
        scene = super().make_scene(difficulty, seed)
        return Scene(task=scene.task, difficulty=scene.difficulty, seed=scene.seed, target=scene.target,
                     poses=scene.poses, goal=dict(GOALS[scene.target]))

    def goal(self, scene: Scene) -> dict[str, str]:
        """The scene's goal: kind and arguments (a copy of ``GOALS[scene.target]``)."""
        return dict(GOALS[scene.target])

    def _drawer_scene(self, scene: Scene) -> Scene:
        """The drawer task's scene for the cabinet (its pose; both drawers shut at reset)."""
        return Scene(task="drawer", difficulty=scene.difficulty, seed=scene.seed, target=0,
                     poses={"cabinet": scene.poses["cabinet"]})

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> None:
        for cube in CUBES:
            x, y, yaw = scene.poses[cube]
            set_free_pose(model, data, f"{cube}_joint", np.array([x, y, C.CUBE_HALF_M]), yaw)
        for plate in PLATES:
            px, py, _ = scene.poses[plate]
            set_static_pose(model, plate, np.array([px, py, pick_place.PLATE_HALF_HEIGHT_M]), 0.0)
        for zone in ZONES:
            zx, zy, _ = scene.poses[zone]
            set_static_pose(model, zone, np.array([zx, zy, objects.PATCH_HALF_THICKNESS_M]), 0.0)
        self._drawer.apply(model, data, self._drawer_scene(scene))

    # -- success ---------------------------------------------------------------------------------------------------
    def goal_reached(self, data: mujoco.MjData, goal: dict[str, str]) -> bool:
        """Whether ``goal``'s own condition holds (the rules of the single tasks), ignoring the rest of the scene."""
        kind = goal["kind"]
        if kind == "pick_place":
            cube, plate = data.site(goal["cube"]).xpos, data.site(goal["plate"]).xpos
            on_plate = np.linalg.norm(cube[:2] - plate[:2]) < pick_place.PLATE_RADIUS_M - pick_place.ON_PLATE_MARGIN_M
            resting = cube[2] < (2 * pick_place.PLATE_HALF_HEIGHT_M + C.CUBE_HALF_M
                                 + pick_place.RESTING_TOLERANCE_M)
            return bool(on_plate and resting)
        if kind == "stack":
            top, bottom = data.site(goal["top"]).xpos, data.site(goal["bottom"]).xpos
            aligned = np.linalg.norm(top[:2] - bottom[:2]) < C.CUBE_HALF_M
            on_top = abs(top[2] - bottom[2] - 2 * C.CUBE_HALF_M) < stack.ON_TOP_TOLERANCE_M
            return bool(aligned and on_top and bottom[2] < C.CUBE_HALF_M + stack.RESTING_TOLERANCE_M)
        if kind == "sweep":
            cube, zone = data.site(goal["cube"]).xpos, data.site(goal["zone"]).xpos
            inside = np.all(np.abs(cube[:2] - zone[:2]) < sweep.ZONE_HALF_M)
            return bool(inside and cube[2] < C.CUBE_HALF_M + sweep.RESTING_TOLERANCE_M)
        if kind == "drawer":
            return bool(self._drawer.opening_m(data)[DRAWERS.index(goal["drawer"])] > drawer_task.OPEN_M)
        raise ValueError(f"unknown tabletop goal kind {kind!r}; kinds are: {', '.join(GOAL_KINDS)}.")

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> bool:
        """The drawn goal is reached and nothing else was done: every drawer the goal does not open stays
        closed (< ``drawer.CLOSED_M``), and a cube the goal does not name stays within ``UNDISTURBED_M`` of its
        start, on the table."""
        goal = GOALS[scene.target]
        if not self.goal_reached(data, goal):
            return False
        opening = self._drawer.opening_m(data)
        if any(opening[i] >= drawer_task.CLOSED_M for i, d in enumerate(DRAWERS) if goal.get("drawer") != d):
            return False
        for cube in CUBES:
            if cube in goal.values():
                continue
            now = data.site(cube).xpos
            start = np.array(scene.poses[cube][:2])
            if np.linalg.norm(now[:2] - start) > UNDISTURBED_M or now[2] > C.CUBE_HALF_M + sweep.RESTING_TOLERANCE_M:
                return False
        return True

    # -- experts ---------------------------------------------------------------------------------------------------
    def plan(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene) -> list:
        goal = GOALS[scene.target]
        kind = goal["kind"]
        if kind == "drawer":
            return drawer_plan(data, goal["drawer"], scene.poses["cabinet"][2])
        if kind == "pick_place":
            px, py, _ = scene.poses[goal["plate"]]
            place_z = 2 * pick_place.PLATE_HALF_HEIGHT_M + C.CUBE_HALF_M + pick_place.RELEASE_ABOVE_PLATE_M
            hover = pick_place.HOVER_Z_M
            return [*pick(goal["cube"], pick_place.GRASP_Z_M, hover, pick_place.GRASP_TRIES,
                          lambda arm, yaw: place_in_hand(arm, goal["cube"], (px, py, place_z), hover, yaw)),
                    GoHome()]
        if kind == "stack":
            top, bottom = goal["top"], goal["bottom"]
            place_z = 3 * C.CUBE_HALF_M + stack.RELEASE_ABOVE_CUBE_M

            def place(arm, yaw: float) -> list:
                return place_in_hand(arm, top, (*arm.data.site(bottom).xpos[:2], place_z), stack.HOVER_Z_M, yaw)

            return [*pick(top, stack.GRASP_Z_M, stack.HOVER_Z_M, stack.GRASP_TRIES, place), GoHome()]
        if kind == "sweep":
            return [*sweep_strokes(self._sweep_route(scene, goal), PUSH), GoHome()]
        raise ValueError(f"unknown tabletop goal kind {kind!r}; kinds are: {', '.join(GOAL_KINDS)}.")

    def _sweep_route(self, scene: Scene, goal: dict[str, str]) -> SweepRoute:
        """The sweep goal's route: its zone, the cabinet's depth axis and handle line, what the push keeps clear of
        (the other cube, the plates, the handles)."""
        cube = goal["cube"]
        other = CUBES[1 - CUBES.index(cube)]
        cabinet = scene.poses["cabinet"]
        handle_x = -drawer_task.DEPTH_M / 2 - drawer_task.HANDLE_STANDOFF_M

        def obstacles(arm) -> list[Obstacle]:
            return ([Obstacle(arm.data.site(other).xpos[:2].copy(), PUSH_AROUND_CUBE_M, PUSHER_AROUND_CUBE_M)]
                    + [Obstacle(arm.data.site(p).xpos[:2].copy(), PUSH_AROUND_PLATE_M, 0.0) for p in PLATES]
                    + [Obstacle(arm.data.site(f"{d}_handle").xpos[:2].copy(), PUSH_AROUND_HANDLE_M,
                                PUSHER_AROUND_HANDLE_M) for d in DRAWERS])

        # the cubes' row and the zones' row run across the table (world y) whatever the cabinet's yaw: the cube
        # goes forward in world +x
        return SweepRoute(cube=cube, zone_xy=np.array(scene.poses[goal["zone"]][:2]), zone_half_m=sweep.ZONE_HALF_M,
                          forward=np.array([1.0, 0.0]),
                          handle_gap_m=lambda point: float(handle_x - _cabinet_frame(cabinet, point)[0]),
                          obstacles=obstacles)


def drawer_plan(data: mujoco.MjData, drawer: str, cabinet_yaw_rad: float) -> list:
    """The drawer task's expert (come down in front of the handle with the fingers part open, slide onto it, close,
    pull ``drawer.PULL_M``, let go, back off) with a hold of ``DRAWER_SETTLE_S`` where the way down ends in front
    of the handle, below the height where DART noise stops, before sliding onto it: the tabletop's cabinet stands
    20 cm further out than the drawer task's, where the noise on the way down leaves the hand centimetres off its
    target when it stops; without the hold the fingers then close in front of the handle."""
    handle = data.site(f"{drawer}_handle").xpos.copy()
    pull_dir = -np.array([math.cos(cabinet_yaw_rad), math.sin(cabinet_yaw_rad), 0.0])
    yaw = nearest_equivalent_yaw(cabinet_yaw_rad + math.pi / 2, math.pi)
    pulled = handle + pull_dir * drawer_task.PULL_M
    up = np.array([0.0, 0.0, drawer_task.HOVER_ABOVE_M])
    front = handle + pull_dir * drawer_task.APPROACH_FRONT_M
    low = np.array([0.0, 0.0, drawer_task.APPROACH_LOW_M])
    backed = pulled + pull_dir * drawer_task.BACK_OFF_M
    return [
        Move((tuple(front + up), tuple(front + low)), yaw, gripper=drawer_task.APPROACH_OPENING),
        Grip(drawer_task.APPROACH_OPENING, dwell_s=DRAWER_SETTLE_S),
        Move((tuple(handle),), yaw, gripper=drawer_task.APPROACH_OPENING),
        Grip(0.0),
        Move((tuple(pulled),), yaw, gripper=0.0, speed_m_s=drawer_task.PULL_SPEED_M_S),
        Grip(1.0),
        Move((tuple(backed), tuple(backed + up)), yaw, gripper=1.0),
        GoHome(),
    ]


def goal_summary(goal: dict[str, Any]) -> str:
    """One line for people: ``pick_place cube_a -> plate_b``, ``drawer drawer_a``."""
    args = [v for k, v in goal.items() if k != "kind"]
    if len(args) == 2:
        return f"{goal['kind']} {args[0]} -> {args[1]}"
    return f"{goal['kind']} {' '.join(args)}"
