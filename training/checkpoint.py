"""Checkpoints (DESIGN §4): config, state dict, normalisation statistics, variant, training-data summary, and the
progress needed by ``--resume``. Written atomically; loaded with ``weights_only=True`` so a file whose unpickling
would run code is refused."""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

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
