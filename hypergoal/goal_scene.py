"""``goal.json``: the scene a goal image was made from, written by ``hypergoal-sim goal`` next to ``goal.png``.

:class:`GoalScene` is its schema (``docs/schemas/goal.schema.json``). The runtime reads it to find the task's
shipped bundle and, on the simulated arm, to rebuild the scene. Keys it does not know are kept and ignored.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from hypergoal.config import IMAGE_SIDE_MAX_PX, TableTexture, load_tasks_config
from hypergoal.errors import HypergoalError
from hypergoal.schema import Invalid, parse, spec

GOAL_JSON_MAX_BYTES = 256 * 1024
TASK_NAME_PATTERN = r"[a-z][a-z0-9_]{0,31}"
#: the largest goal index (``target``) a goal.json may name
GOAL_INDEX_MAX = 255


class GoalInputError(HypergoalError):
    """The goal image or its scene file is missing or unreadable (exit code 1)."""


def difficulty_names() -> tuple[str, ...]:
    """The difficulty levels of ``config/tasks.yaml``."""
    return tuple(load_tasks_config().difficulties)


@dataclass(frozen=True)
class GoalCamera:
    """The simulated camera the goal image was rendered with."""

    EXTRA_KEYS = True
    name: str = spec("camera name")
    width_px: int = spec("image width [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    height_px: int = spec("image height [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    fovy_deg: float | None = spec("vertical field of view [deg]", default=None, gt=0, lt=180)
    pos_m: tuple[float, float, float] | None = spec("camera position, world frame [m]", default=None)
    lookat_m: tuple[float, float, float] | None = spec("point the camera looks at, world frame [m]", default=None)


@dataclass(frozen=True)
class SceneDraw:
    """One episode's scene randomisation (``config/randomize.yaml``, ``sim_bridge/randomize.py``): every drawn
    value, so the scene can be rendered again from it. Stored as JSON in a demo's ``scene_draw`` attribute and in
    goal.json's ``scene_draw``."""

    level: str = spec("the level of config/randomize.yaml it was drawn at", pattern=r"[a-z][a-z0-9_]{0,31}")
    light_yaw_rad: float = spec("the key and fill lights turned about the vertical through the table centre [rad]",
                                ge=-3.1416, le=3.1416)
    light_pitch_rad: float = spec("... and tilted about the horizontal y axis through it [rad]", ge=-0.5, le=0.5)
    light_intensity_gain: float = spec("gain on the key and fill lights' diffuse intensity", ge=0, le=10)
    headlight_gain: float = spec("gain on the headlight's ambient and diffuse intensity", ge=0, le=10)
    light_colour_temperature: float = spec("every light's red scaled by 1 + this, its blue by 1 - this",
                                           ge=-0.5, le=0.5)
    table_texture: TableTexture = spec("the table's texture (plain: none)")
    table_value_gain: float = spec("gain on the table colour's brightness", ge=0, le=10)
    table_saturation_gain: float = spec("gain on the table colour's saturation (0: grey)", ge=0, le=2)
    camera_offset_m: tuple[float, float, float] = spec("camera position offset, world frame [m]")
    camera_rotation_rad: tuple[float, float, float] = spec("camera rotation, axis-angle vector in the world frame "
                                                           "[rad]")

    def check(self) -> None:
        for name in ("camera_offset_m", "camera_rotation_rad"):
            if max(abs(v) for v in getattr(self, name)) > 1:
                raise Invalid(name, f"must be within [-1, 1] per axis, got {list(getattr(self, name))}")


@dataclass(frozen=True)
class GoalScene:
    """``goal.json``: task, difficulty and seed of the scene; the rest describes it for people and tools."""

    EXTRA_KEYS = True
    task: str = spec("task name (hypergoal-sim goal --task)", pattern=TASK_NAME_PATTERN)
    difficulty: str = spec("difficulty level of config/tasks.yaml (d0, d1, d2)", pattern=r"d[0-9]{1,2}")
    seed: int = spec("scene seed", ge=0, lt=2**63)
    target: int | None = spec("which of the task's goal candidates the expert completes (0 or 1; tabletop: the "
                              "index of its goal)", default=None, ge=0, le=GOAL_INDEX_MAX)
    goal: dict[str, str] | None = spec("the goal drawn, for a task with a mixture of goals (tabletop): kind -> "
                                       "pick_place, stack, sweep or drawer, and its objects by role",
                                       default=None, pattern=r"[a-z_]{1,16}", min_items=1, max_items=8)
    poses: dict[str, tuple[float, float, float]] | None = spec(
        "object name -> (x [m], y [m], yaw [rad]) on the table", default=None, pattern=r"[A-Za-z0-9_]{1,64}",
        max_items=64)
    camera: GoalCamera | None = spec("the camera the goal image was rendered with", default=None)
    image: str | None = spec("the goal image's file name", default=None)
    expert_steps: int | None = spec("control ticks the scripted expert took", default=None, ge=0)
    scene_draw: SceneDraw | None = spec("the scene randomisation the goal image was rendered under "
                                        "(hypergoal-sim goal --randomize); absent: none", default=None)

    def check(self) -> None:
        known = difficulty_names()
        if known and self.difficulty not in known:
            raise Invalid("difficulty", f"must be one of {', '.join(known)}, got {self.difficulty!r}")

    def as_dict(self) -> dict:
        """task, difficulty and seed as the runtime passes them on (plain values)."""
        return {"task": self.task, "difficulty": self.difficulty, "seed": self.seed}


def read_goal_scene(path: Path) -> GoalScene:
    """Parse and validate ``path`` (goal.json); a GoalInputError in one sentence otherwise."""
    hint = "write it again with `hypergoal-sim goal` or delete it and pass --task, --difficulty and --seed"
    if path.stat().st_size > GOAL_JSON_MAX_BYTES:
        raise GoalInputError(f"{path} is larger than {GOAL_JSON_MAX_BYTES // 1024} KiB, far more than a goal.json; "
                             f"{hint}.")
    try:
        raw = json.loads(path.read_bytes().decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise GoalInputError(f"{path} is not valid JSON ({getattr(err, 'msg', None) or type(err).__name__}); "
                             f"{hint}.") from None
    except RecursionError:
        raise GoalInputError(f"{path} nests too deeply to be a goal.json; {hint}.") from None
    return parse(GoalScene, raw, what=str(path), hint=hint, error=GoalInputError)
