"""Held-out demos named by a checkpoint (its validation split), for the parity check and the goal-threshold
calibration: read from the training files when they are at hand, else the frames the checkpoint carries."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from hypergoal.training.checkpoint import unpack_held_out
from hypergoal.training.data import DataConfig
from hypergoal.training.goal_threshold import HeldOutDemo, spread

__all__ = ["HeldOutDemo", "carried_held_out", "load_held_out", "parity_demos", "spread", "training_env"]


def training_env(summary: dict) -> list[dict]:
    """``env_kwargs`` of every training file (task, difficulty, control_hz, image_size, ...): as the checkpoint's
    data summary carries them, or read from the files still readable here (checkpoints that do not carry them)."""
    if "env_kwargs" in summary:
        return [dict(env) for env in summary["env_kwargs"]]
    envs = []
    for file in summary.get("files", []):
        try:
            with h5py.File(file, "r") as f:
                envs.append(json.loads(f["data"].attrs["env_args"]).get("env_kwargs", {}))
        except (OSError, KeyError, ValueError, TypeError):
            continue
    return envs


def load_held_out(summary: dict, cfg: DataConfig, max_demos: int) -> list[HeldOutDemo]:
    """Up to ``max_demos`` of the checkpoint's validation demos, spread over its files, whose files are still
    readable here, at the camera's resolution."""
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
                success = np.asarray(group["rewards"][()]).reshape(-1) > 0.5 if "rewards" in group else None
        except (OSError, KeyError):
            continue
        if len(images) >= 2:
            demos.append(HeldOutDemo(label, images, proprio, success))
    return demos


def carried_held_out(ckpt: dict) -> list[HeldOutDemo]:
    """The held-out frames the checkpoint carries (a few frames of a few validation demos, first to last), as
    demos without a success signal; [] for a checkpoint that carries none."""
    demos = []
    for raw in ckpt.get("held_out_frames") or []:
        name, images, proprio = unpack_held_out(raw)
        if len(images) >= 2:
            demos.append(HeldOutDemo(name, images, proprio, None))
    return demos


def parity_demos(ckpt: dict, path: Path, demos: list[HeldOutDemo], log=print) -> list[HeldOutDemo]:
    """What the parity check samples from: the validation demos read here, else the frames the checkpoint
    carries, else [] (random inputs, with a warning that names why)."""
    if demos:
        return demos
    carried = carried_held_out(ckpt)
    if carried:
        log(f"parity check on the held-out frames {path.name} carries ({sum(len(d.images) for d in carried)} frames "
            f"of {len(carried)} validation demos; their files are not readable here)")
        return carried
    log(f"warning: the parity check runs on random inputs: {path} carries no held-out frames (it was written "
        f"before checkpoints carried them) and its validation demos are not readable here; export it where its "
        f"training files are for a check on real frames.")
    return []
