"""Small demo files and a tiny training config, written by the tests themselves."""

from pathlib import Path

import h5py
import numpy as np
import yaml

TINY_CONFIG = {
    "data": {"image_size_px": 32, "chunk": 2, "valid_fraction": 0.25},
    "model": {"latent_dim": 16, "policy_hidden": [32, 32], "cond_dim": 24, "blocks": 2, "width": 16,
              "encoder_channels": 8, "encoder_keypoints": 8, "gcbc_hidden": [64, 64], "hyperzero_width": 32,
              "dynamics_hidden": 32},
    "optim": {"lr": 0.003, "batch_size": 32},
    "stages": {"pretrain_epochs": 1, "policy_epochs": 4, "finetune_epochs": 0},
    "threads": 1, "val_batches": 2,
}


def write_config(path: Path, **overrides) -> Path:
    cfg = {k: (dict(v) if isinstance(v, dict) else v) for k, v in TINY_CONFIG.items()}
    for section, values in overrides.items():
        cfg[section] = {**cfg.get(section, {}), **values} if isinstance(values, dict) else values
    path.write_text(yaml.safe_dump(cfg))
    return path


def write_demos(path: Path, demos: int = 8, frames: int = 20, *, seed: int = 0, privileged: bool = True,
                image_px: int = 64, drop_key: str | None = None) -> Path:
    """Demos whose next joint target is a smooth function of the current joints, with a square in the image
    that moves with the first joint (so images carry the state)."""
    rng = np.random.default_rng(seed)
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = "{}"
        for d in range(demos):
            start = rng.uniform(-0.5, 0.5, 7)
            t = np.linspace(0, 1, frames)[:, None]
            joints = (start + 0.3 * t).astype(np.float32)
            gripper = np.where(t > 0.5, 0.0, 1.0).astype(np.float32)
            actions = np.concatenate([joints + 0.3 / frames, gripper], axis=1).astype(np.float32)
            images = np.zeros((frames, image_px, image_px, 3), np.uint8)
            for i in range(frames):
                x = int((joints[i, 0] + 1) / 2 * (image_px - 8))
                images[i, 20:28, x:x + 8] = (255, 60, 30)
            g = data.create_group(f"demo_{d}")
            g.attrs["num_samples"] = frames
            g.create_dataset("actions", data=actions)
            obs = {"agentview_image": images, "joint_pos": joints, "gripper": gripper}
            if privileged:
                obs.update(eef_pos=joints[:, :3], object_pos=joints[:, 3:6], grasp=1 - gripper)
            if drop_key:
                obs.pop(drop_key)
            for key, value in obs.items():
                g.create_dataset(f"obs/{key}", data=value)
    return path
