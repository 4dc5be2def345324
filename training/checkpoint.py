"""Checkpoints (DESIGN §4): config, state dict, normalisation statistics, variant, training-data summary, and the
progress needed by ``--resume``. Written atomically; loaded with ``weights_only=True`` so a file whose unpickling
would run code is refused.

What the export needs travels in it, so that a checkpoint exports on a machine without its training data:
``robot`` (the arm it was checked against), ``held_out_frames`` (a few validation frames at the camera's resolution
with their proprioception, for the parity check; see :func:`pack_held_out`) and, once training has finished,
``goal_calibration`` (the goal threshold epsilon calibrated on the validation demos, or None when there were none
to calibrate on). Checkpoints written before these keys existed lack them; the export says what to do then.
"""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from hypergoal.errors import HypergoalError

FORMAT = "hypergoal-checkpoint"
VERSION = 1


class CheckpointError(HypergoalError):
    """A checkpoint is missing, unreadable, unsafe or of another format (exit code 1)."""


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` to ``path`` through a temporary file, so a crash never leaves half a checkpoint."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.partial")
    torch.save({"format": FORMAT, "version": VERSION, **payload}, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: Path | str) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint`, refusing anything else with one clear sentence."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}; give the model.pt that hypergoal-train wrote.")
    if not zipfile.is_zipfile(path):  # torch.save writes a zip archive; anything else is truncated or foreign
        raise CheckpointError(f"{path} is not a readable checkpoint (truncated or another kind of file).")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:
        raise CheckpointError(f"{path} holds objects whose loading could run code; only checkpoints written by "
                              f"hypergoal-train are accepted.") from err
    except (RuntimeError, EOFError, zipfile.BadZipFile, OSError) as err:
        raise CheckpointError(f"{path} is not a readable checkpoint (truncated or another kind of file).") from err
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a hypergoal checkpoint; give the model.pt that hypergoal-train wrote.")
    if ckpt.get("version") != VERSION:
        raise CheckpointError(f"{path} has checkpoint version {ckpt.get('version')}, this hypergoal reads "
                              f"version {VERSION}.")
    return ckpt


def pack_held_out(name: str, images: np.ndarray, proprio: np.ndarray) -> dict[str, Any]:
    """One demo's held-out frames as checkpoint values: images (K, H, W, 3) uint8 as lossless PNGs (1-d uint8
    tensors), proprio (K, J+G) float32 [rad, opening]; :func:`unpack_held_out` reads them back exactly."""
    pngs = []
    for image in images:
        ok, png = cv2.imencode(".png", np.ascontiguousarray(image))
        if not ok:
            raise CheckpointError(f"cannot encode a held-out frame of {name} as PNG; report this with the data.")
        pngs.append(torch.from_numpy(png.reshape(-1).copy()))
    return {"name": name, "images_png": pngs, "proprio": torch.from_numpy(np.asarray(proprio, np.float32))}


def unpack_held_out(raw: dict[str, Any]) -> tuple[str, np.ndarray, np.ndarray]:
    """(name, images (K, H, W, 3) uint8, proprio (K, J+G) float32) from :func:`pack_held_out`'s values."""
    try:
        images = np.stack([cv2.imdecode(png.numpy(), cv2.IMREAD_UNCHANGED) for png in raw["images_png"]])
        proprio = raw["proprio"].numpy().astype(np.float32)
        name = str(raw["name"])
    except (KeyError, AttributeError, TypeError, ValueError, cv2.error) as err:
        raise CheckpointError(f"the checkpoint's held-out frames are unreadable ({type(err).__name__}); "
                              f"retrain it or export it next to its training data.") from err
    if images.ndim != 4 or images.shape[3] != 3 or images.dtype != np.uint8 or len(proprio) != len(images):
        raise CheckpointError(f"the checkpoint's held-out frames of {name} are {images.dtype} {images.shape} with "
                              f"{len(proprio)} proprio rows, not (K, H, W, 3) uint8 with K rows; retrain it.")
    return name, images, proprio
