"""Held-out demos named by a checkpoint (its validation split), read at the camera's resolution for the parity
check and the goal-threshold calibration."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from hypergoal.training.data import DataConfig


@dataclass(frozen=True)
class HeldOutDemo:
    """One validation demo: images (T, H, W, 3) uint8 as the camera gave them, proprio (T, J+G) [rad, opening],
    success (T,) bool from the stored ``rewards`` or None when the file has none."""

    name: str
    images: np.ndarray
    proprio: np.ndarray
    success: np.ndarray | None


def training_env(files: list[str]) -> list[dict]:
    """``env_kwargs`` of every readable training file (task, difficulty, control_hz, image_size, ...)."""
    envs = []
    for file in files:
        try:
            with h5py.File(file, "r") as f:
                envs.append(json.loads(f["data"].attrs["env_args"]).get("env_kwargs", {}))
        except (OSError, KeyError, ValueError, TypeError):
            continue
    return envs


def spread(names: list[str], count: int) -> list[str]:
    """``count`` names evenly spaced over ``names`` (all of them when there are fewer), in order.

    The validation split is listed file by file, so its first names are all from the first file (the easiest
    difficulty); evenly spaced ones cover every file the model was trained on."""
    if len(names) <= count:
        return list(names)
    return [names[i] for i in np.linspace(0, len(names) - 1, count).round().astype(int)]


def load_held_out(summary: dict, cfg: DataConfig, max_demos: int) -> list[HeldOutDemo]:
    """Up to ``max_demos`` of the checkpoint's validation demos, spread over its files, whose files are still
    readable here."""
    demos = []
    for label in spread(summary.get("valid_demo_names", []), max_demos):
        file, _, demo = label.rpartition(":")
        if not Path(file).is_file():
            continue
        try:
            with h5py.File(file, "r") as f:
                group = f["data"][demo]
                obs = group["obs"]
                images = obs[cfg.image_key][()]
                proprio = np.concatenate([np.asarray(obs[k][()], np.float32).reshape(len(images), -1)
                                          for k in (cfg.joint_key, cfg.gripper_key)], axis=1)
                success = np.asarray(group["rewards"][()]) > 0.5 if "rewards" in group else None
        except (OSError, KeyError):
            continue
        if len(images) >= 2:
            demos.append(HeldOutDemo(label, images, proprio, success))
    return demos
