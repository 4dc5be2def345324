"""The tabletop's sweep expert: pushes with the closed fingers that bring a cube into its zone from the robot's side.

As in sweep, the closed fingers push with their broad side and each stroke is planned from where the cube is then;
the tabletop also holds another cube, two plates and the cabinet's handles just beyond the zones, hence its rules:

- a stroke pushes straight at its target, the fingers' flat side across that direction (which turns the cube
  flush with them), and moves the cube at most ``MAX_STROKE_M``; a face normal when that way is blocked;
- the cube aims ``AIM_SHORT_M`` short of the zone's centre (toward the robot) and stops once it is
  ``INSIDE_MARGIN_M`` inside the zone's edges, so a stroke that drifts carries it deeper into the zone rather than
  past it toward the handles;
- a stroke starts only where the pusher stays ``HANDLE_GAP_M`` in front of the handles' axis: the pusher never
  comes down between a handle and its drawer (where pushing back toward the robot pulls the drawer open);
- when the cube's straight way to the zone would pass the other cube, a plate or a handle, it follows the shortest
  route around them (a search on a 1 cm grid), each stroke to the farthest point of it in clear sight.

A stroke whose cube path or pusher would pass an obstacle is never made; with no safe stroke left the expert stops.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

import numpy as np

from hypergoal.sim_bridge.expert import Move, Replan, nearest_equivalent_yaw

#: the cube aims this far short of the zone's centre, along ``SweepRoute.forward`` toward the robot [m]
AIM_SHORT_M = 0.02
#: pushing stops once the cube's centre is this far inside each of the zone's edges [m]
INSIDE_MARGIN_M = 0.015
#: a stroke's start (the TCP, before it comes down) stays this far in front of the handles' axis [m]: the pusher
#: reaches up to ~3.5 cm from the TCP (2 cm along the stroke, 2.5 cm across), the handle is 0.8 cm thick
HANDLE_GAP_M = 0.06
#: a stroke moves the cube at most this far [m]: over a longer push the cube turns and slides along the pusher, so
#: the next stroke, planned from where it is, squares it up again
MAX_STROKE_M = 0.09
#: a stroke that would move the cube less than this is not made [m]
MIN_STROKE_M = 0.005
#: the route to the zone keeps this much more than the obstacles' radii [m]: room for the cube's drift on the way
ROUTE_MARGIN_M = 0.02
#: the route search's grid: cell side [m], and the table area it covers: depth (along ``forward``) and lateral
#: offset from the robot base [m]
GRID_M = 0.01
GRID_DEPTH_M = (0.30, 0.75)
GRID_LATERAL_M = (-0.34, 0.34)
#: the cube's route keeps its centre this far in front of the handles' axis [m]
ROUTE_HANDLE_GAP_M = 0.06
#: see :func:`_clear` [m]
RELAX_M = 0.005
MAX_STROKES = 8


class Obstacle(NamedTuple):
    """Something a push keeps clear of: ``centre_xy`` (2,) [m]; ``radius_m`` [m] that the cube's path keeps from
    it; ``pusher_radius_m`` [m] that the pusher's way down and to the cube keeps (0: the pusher passes over it,
    as over a plate)."""

    centre_xy: np.ndarray
    radius_m: float
    pusher_radius_m: float


@dataclass(frozen=True)
class SweepRoute:
    """What the tabletop's sweep expert needs of the scene.

    ``cube``: the site of the cube to push. ``zone_xy`` (2,) [m] the zone's centre, ``zone_half_m`` its half side
    (zones are square and axis-aligned). ``forward`` (2,) unit vector from the robot toward the zones.
    ``handle_gap_m(point)``: how far [m] the point (2,) lies in front of the handles' axis (negative: beyond it).
    ``obstacles(arm)``: what the cube's path and the pusher's way down and to the cube keep clear of, where it is
    now."""

    cube: str
    zone_xy: np.ndarray
    zone_half_m: float
    forward: np.ndarray
    handle_gap_m: Callable[[np.ndarray], float]
    obstacles: Callable[[Any], list[Obstacle]]


@dataclass(frozen=True)
class PusherGeometry:
    """Heights are TCP heights above the table [m]: ``hover_z_m`` travel, ``push_z_m`` pushing. ``standoff_m``: the
    TCP's distance from the cube's centre when the pusher touches its face; ``approach_gap_m`` free space before a
    stroke; ``retreat_m`` back-off along the stroke before lifting [m]; ``speed_m_s`` stroke speed [m/s]."""

    hover_z_m: float
    push_z_m: float
    standoff_m: float
    approach_gap_m: float
    retreat_m: float
    speed_m_s: float


def segment_clearance_m(start: np.ndarray, end: np.ndarray, point: np.ndarray) -> float:
    """Distance [m] from ``point`` (2,) to the segment ``start``-``end`` (each (2,))."""
    d = end - start
    u = 0.0 if float(d @ d) < 1e-12 else float(np.clip((point - start) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(start + u * d - point))


def _clear(start: np.ndarray, end: np.ndarray, blockers: list[Obstacle], cube_xy: np.ndarray | None = None,
           *, pusher: bool = False, margin_m: float = 0.0) -> bool:
    """Whether the segment ``start``-``end`` (each (2,) [m]) keeps every blocker's radius (its pusher radius with
    ``pusher``) plus ``margin_m``. With ``cube_xy``, a blocker the cube is already nearer than that only needs the
    segment to come no nearer than the cube is now, less ``RELAX_M``."""
    for centre, path_radius_m, pusher_radius_m in blockers:
        radius = (pusher_radius_m if pusher else path_radius_m) + margin_m
        if radius <= 0.0:
            continue
        if cube_xy is not None:
            radius = min(radius, float(np.linalg.norm(cube_xy - centre)) - RELAX_M)
        if segment_clearance_m(start, end, centre) < radius:
            return False
    return True


def inside_zone(route: SweepRoute, cube_xy: np.ndarray) -> bool:
    """Whether the cube centre (2,) [m] is ``INSIDE_MARGIN_M`` inside every edge of the zone."""
    return bool(np.all(np.abs(cube_xy - route.zone_xy) < route.zone_half_m - INSIDE_MARGIN_M))


def leg_target(route: SweepRoute, cube_xy: np.ndarray, blockers: list[Obstacle]) -> np.ndarray:
    """Where the next stroke takes the cube (2,) [m]: the aim point when the straight way there is clear; else the
    farthest point of the shortest route (:func:`grid_route`) that the cube sees clear from where it is; the aim
    point when there is no route."""
    aim = route.zone_xy - route.forward * AIM_SHORT_M
    if _clear(cube_xy, aim, blockers, cube_xy, margin_m=ROUTE_MARGIN_M):
        return aim
    path = grid_route(route, cube_xy, aim, blockers)
    if path is None:
        return aim
    for point in reversed(path[1:]):
        if _clear(cube_xy, point, blockers, cube_xy, margin_m=ROUTE_MARGIN_M):
            return point
    return path[1] if len(path) > 1 else aim


def grid_route(route: SweepRoute, start_xy: np.ndarray, goal_xy: np.ndarray,
               blockers: list[Obstacle]) -> list[np.ndarray] | None:
    """The shortest way (8-connected cells of ``GRID_M``) for the cube's centre from ``start_xy`` to ``goal_xy``
    (each (2,) [m]) that keeps ``ROUTE_MARGIN_M`` more than every obstacle's radius (no nearer than now to one the
    cube is already within) and ``ROUTE_HANDLE_GAP_M`` in front of the handles, inside the grid's table area: the
    points (2,) [m] from ``start_xy`` to ``goal_xy``, or None when there is none."""
    lateral = np.array([-route.forward[1], route.forward[0]])
    depths = np.arange(GRID_DEPTH_M[0], GRID_DEPTH_M[1] + 1e-9, GRID_M)
    sides = np.arange(GRID_LATERAL_M[0], GRID_LATERAL_M[1] + 1e-9, GRID_M)
    cells = depths[:, None, None] * route.forward + sides[None, :, None] * lateral  # (D, L, 2)
    free = np.array([[route.handle_gap_m(c) >= ROUTE_HANDLE_GAP_M for c in row] for row in cells])
    for centre, radius, _ in blockers:
        keep = min(radius + ROUTE_MARGIN_M, float(np.linalg.norm(start_xy - centre)) - RELAX_M)
        free &= np.linalg.norm(cells - centre, axis=-1) >= keep

    def cell_of(point: np.ndarray) -> tuple[int, int]:
        return (int(np.clip(round((point @ route.forward - depths[0]) / GRID_M), 0, len(depths) - 1)),
                int(np.clip(round((point @ lateral - sides[0]) / GRID_M), 0, len(sides) - 1)))

    start, goal = cell_of(start_xy), cell_of(goal_xy)
    free[start] = free[goal] = True
    came_from: dict[tuple[int, int], tuple[int, int]] = {}
    cost = {start: 0.0}
    frontier = [(0.0, start)]
    while frontier:
        so_far, cell = heapq.heappop(frontier)
        if cell == goal:
            break
        if so_far > cost[cell]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                nxt = (cell[0] + di, cell[1] + dj)
                if (di, dj) == (0, 0) or not (0 <= nxt[0] < len(depths) and 0 <= nxt[1] < len(sides)) \
                        or not free[nxt]:
                    continue
                new_cost = so_far + math.hypot(di, dj)
                if new_cost < cost.get(nxt, math.inf):
                    cost[nxt], came_from[nxt] = new_cost, cell
                    heapq.heappush(frontier, (new_cost, nxt))
    if goal not in cost:
        return None
    cells_back = [goal]
    while cells_back[-1] != start:
        cells_back.append(came_from[cells_back[-1]])
    points = [cells[c] for c in reversed(cells_back)]
    return [np.asarray(start_xy, float), *points[1:-1], np.asarray(goal_xy, float)]


def stroke_directions(cube_yaw_rad: float, to_go: np.ndarray) -> list[np.ndarray]:
    """Unit (2,) directions a stroke may push in, best first: straight at the target, ``to_go`` (2,) [m] away,
    then the cube's four face normals. Straight at the target, the flat pusher (wider than the cube) turns the
    cube flush with it as it pushes, so the cube does not drift sideways as it does pushed along a turned face
    normal; the face normals are for when that way is blocked."""
    normals = [np.array([math.cos(cube_yaw_rad + k * math.pi / 2), math.sin(cube_yaw_rad + k * math.pi / 2)])
               for k in range(4)]
    distance = float(np.linalg.norm(to_go))
    return normals if distance < 1e-9 else [to_go / distance, *normals]


def sweep_strokes(route: SweepRoute, geometry: PusherGeometry) -> list:
    """The plan (one :class:`Replan`, which plans each stroke from where the cube is) that pushes ``route.cube``
    into its zone; at most ``MAX_STROKES`` strokes."""
    g = geometry

    def stroke(arm, strokes_left: int) -> list:
        site = arm.data.site(route.cube)
        cube = site.xpos[:2].copy()
        if inside_zone(route, cube) or strokes_left == 0:
            return []
        rot = site.xmat.reshape(3, 3)
        cube_yaw = math.atan2(rot[1, 0], rot[0, 0])
        blockers = route.obstacles(arm)
        to_go = leg_target(route, cube, blockers) - cube
        best: tuple[float, np.ndarray] | None = None
        for normal in stroke_directions(cube_yaw, to_go):
            length = float(normal @ to_go)
            start = cube - normal * (g.standoff_m + g.approach_gap_m)
            safe = (length >= MIN_STROKE_M and route.handle_gap_m(start) >= HANDLE_GAP_M
                    and _clear(cube, cube + normal * length, blockers, cube)
                    and _clear(start, cube, blockers, cube, pusher=True))
            if safe and (best is None or length > best[0]):
                best = (length, normal)
        if best is None:
            return []
        length, normal = best
        length = min(length, MAX_STROKE_M)
        # The TCP's x axis at yaw psi is (cos psi, sin psi): lay the fingers' broad side on the face.
        yaw = nearest_equivalent_yaw(math.atan2(normal[1], normal[0]), math.pi)
        start = cube - normal * (g.standoff_m + g.approach_gap_m)
        end = cube + normal * (length - g.standoff_m)
        back = end - normal * g.retreat_m
        return [
            Move(((*start, g.hover_z_m), (*start, g.push_z_m)), yaw, gripper=0.0, speed_m_s=g.speed_m_s),
            Move(((*end, g.push_z_m),), yaw, gripper=0.0, speed_m_s=g.speed_m_s),
            Move(((*back, g.push_z_m), (*back, g.hover_z_m)), yaw, gripper=0.0),
            Replan(lambda now: stroke(now, strokes_left - 1)),
        ]

    return [Replan(lambda arm: stroke(arm, MAX_STROKES))]
