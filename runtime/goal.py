"""Goal inputs of hypergoal-run: the goal image, the scene it was made from (goal.json), the default bundles."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

import hypergoal
from hypergoal.errors import HypergoalError, UsageError

#: models/index.yaml maps task -> variant -> bundle folder (relative to models/); a task's first entry is its default
MODELS_INDEX = "index.yaml"
#: the folder the package ships its data in (models/, examples/), next to hypergoal/__init__.py
PACKAGE_DATA_DIR = Path(hypergoal.__file__).resolve().parent


class GoalInputError(HypergoalError):
    """The goal image or its scene file is missing or unreadable (exit code 1)."""


@dataclass(frozen=True)
class Goal:
    """The goal image (H, W, 3) uint8 RGB and, when a goal.json sits next to it, the scene it shows."""

    image: np.ndarray
    scene: dict | None


def load_goal(path: Path | str) -> Goal:
    """Read a goal PNG (any 8-bit RGB image file) and the ``goal.json`` written next to it by hypergoal-sim goal."""
    path = find_goal(path)
    if not path.is_file():
        raise GoalInputError(f"no goal image at {path}; make one with `hypergoal-sim goal` or give its path.")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise GoalInputError(f"{path} is not a readable image; give a PNG or JPEG goal image.")
    if raw.dtype != np.uint8:
        raise GoalInputError(f"{path} has {raw.dtype} pixels; the goal image must be 8-bit RGB like the camera's.")
    if raw.ndim != 3 or raw.shape[2] != 3:
        channels = 1 if raw.ndim == 2 else raw.shape[2]
        raise GoalInputError(f"{path} has {channels} channel(s); the goal image must be 3-channel RGB like the "
                             f"camera's (it is rejected, not converted).")
    image = cv2.cvtColor(raw, cv2.COLOR_BGR2RGB)
    scene_path = path.with_suffix(".json")
    scene = None
    if scene_path.is_file():
        try:
            scene = json.loads(scene_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise GoalInputError(f"{scene_path} is not valid JSON ({err.msg if hasattr(err, 'msg') else err}); "
                                 f"write it again with `hypergoal-sim goal`.") from err
        if not isinstance(scene, dict) or not {"task", "difficulty", "seed"} <= set(scene):
            raise GoalInputError(f"{scene_path} lacks task, difficulty or seed; write it again with "
                                 f"`hypergoal-sim goal`.")
    return Goal(image, scene)


def models_dir() -> Path:
    """Where shipped bundles live: $HYPERGOAL_MODELS, else the models/ folder installed with the package (in a
    checkout, hypergoal/models links to the repository's models/)."""
    env = os.environ.get("HYPERGOAL_MODELS")
    return Path(env) if env else (PACKAGE_DATA_DIR / "models").resolve()


def examples_dir() -> Path:
    """The example goals installed with the package: examples/<task>/goal.png and goal.json."""
    return (PACKAGE_DATA_DIR / "examples").resolve()


def find_goal(path: Path | str) -> Path:
    """``path``, or for a relative ``examples/<task>/goal.png`` that the working folder does not have, the example
    goal installed with the package (so the Quickstart's command works from any folder after a wheel install)."""
    path = Path(path)
    if path.is_absolute() or path.exists() or path.parts[:1] != ("examples",):
        return path
    shipped = examples_dir().joinpath(*path.parts[1:])
    return shipped if shipped.is_file() else path


def shipped_bundles(task: str) -> dict[str, Path]:
    """variant -> the bundle folder models/index.yaml ships for ``task``, in its order (the first is the default);
    empty for a task it does not list."""
    index_path = models_dir() / MODELS_INDEX
    index = yaml.safe_load(index_path.read_text()) if index_path.is_file() else {}
    return {variant: models_dir() / folder for variant, folder in ((index or {}).get(task) or {}).items()}


def default_bundle(task: str | None, variant: str | None = None) -> Path:
    """The shipped bundle for ``task`` and ``variant`` (models/index.yaml; ``None``: the task's first, best-scoring
    entry), or a clear error saying what to pass."""
    if task is None:
        raise GoalInputError("no --bundle was given and the goal has no goal.json naming its task; pass --bundle "
                             "DIR (a folder written by hypergoal-export).")
    shipped = shipped_bundles(task)
    folder = next(iter(shipped.values()), None) if variant is None else shipped.get(variant)
    if folder is None:
        which = "" if variant is None else f"{variant} "
        others = f" (shipped for it: {', '.join(shipped)})" if shipped else ""
        raise GoalInputError(f"no {which}bundle ships for the task {task!r}{others}; pass --bundle DIR (a folder "
                             f"written by hypergoal-export).")
    return folder


def check_variant(asked: str | None, bundle_variant: str, bundle: Path | str) -> None:
    """A UsageError when ``--variant`` asks for another model than the ``--bundle`` given holds."""
    if asked is not None and asked != bundle_variant:
        raise UsageError(f"--variant {asked} asks for another model than the {bundle_variant} bundle {bundle}; "
                         f"drop --variant or give a {asked} bundle.")
