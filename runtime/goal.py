"""Goal inputs of hypergoal-run: the goal image, the scene it was made from (goal.json), the default bundles."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

import hypergoal
from hypergoal.errors import UsageError
from hypergoal.goal_scene import GoalInputError, read_goal_scene
from hypergoal.manifest import IMAGE_SIDE_MAX_PX

#: models/index.yaml maps task -> variant -> bundle folder (relative to models/); a task's first entry is its default
MODELS_INDEX = "index.yaml"
#: the folder the package ships its data in (models/, examples/), next to hypergoal/__init__.py
PACKAGE_DATA_DIR = Path(hypergoal.__file__).resolve().parent


#: a goal image may be at most this many pixels on a side; its header is read before anything is decoded
GOAL_IMAGE_SIDE_MAX_PX = IMAGE_SIDE_MAX_PX
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


@dataclass(frozen=True)
class Goal:
    """The goal image (H, W, 3) uint8 RGB and, when a goal.json sits next to it, the scene it shows (task,
    difficulty, seed as validated by :class:`hypergoal.goal_scene.GoalScene`)."""

    image: np.ndarray
    scene: dict | None


def image_header_size(path: Path) -> tuple[int, int] | None:
    """(width, height) [px] from a PNG or JPEG file's header, without decoding it; None for any other file."""
    with open(path, "rb") as f:
        head = f.read(24)
        if head.startswith(_PNG_SIGNATURE) and head[12:16] == b"IHDR":
            return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
        if not head.startswith(b"\xff\xd8"):
            return None
        f.seek(2)
        while True:  # JPEG: walk the marker segments to the first start-of-frame
            marker = f.read(2)
            if len(marker) < 2 or marker[0] != 0xFF:
                return None
            if marker[1] in (0x01, *range(0xD0, 0xD8)):
                continue
            length = f.read(2)
            if len(length) < 2:
                return None
            if marker[1] in _JPEG_SOF:
                frame = f.read(5)
                return (int.from_bytes(frame[3:5], "big"), int.from_bytes(frame[1:3], "big")) if len(frame) == 5 \
                    else None
            f.seek(int.from_bytes(length, "big") - 2, 1)


def load_goal(path: Path | str) -> Goal:
    """Read a goal PNG or JPEG (8-bit RGB) and the ``goal.json`` written next to it by hypergoal-sim goal. The
    image's size is read from its header and refused above :data:`GOAL_IMAGE_SIDE_MAX_PX` before it is decoded."""
    path = find_goal(path)
    if not path.is_file():
        raise GoalInputError(f"no goal image at {path}; make one with `hypergoal-sim goal` or give its path.")
    size = image_header_size(path)
    if size is None:
        raise GoalInputError(f"{path} is not a readable image (its header is neither PNG nor JPEG); give the goal "
                             f"image as PNG (hypergoal-sim goal writes one) or JPEG.")
    if not (1 <= min(size) and max(size) <= GOAL_IMAGE_SIDE_MAX_PX):
        raise GoalInputError(f"{path} is {size[0]}x{size[1]} px, beyond the {GOAL_IMAGE_SIDE_MAX_PX} px a side a "
                             f"goal image may have; give a frame of the arm's camera (it was not decoded).")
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
    scene = read_goal_scene(scene_path).as_dict() if scene_path.is_file() else None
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
