"""Small untrained checkpoints of every variant, written the way hypergoal-train writes them (no training run)."""

from pathlib import Path

import numpy as np
import torch

from hypergoal.training.checkpoint import save_checkpoint
from hypergoal.training.config import TrainConfig
from hypergoal.training.data import DataConfig, DemoStore, NormStats
from hypergoal.training.trainer import build_policy, calibrate_goal, held_out_payload
from tests.train_fixtures import TINY_CONFIG


def tiny_config(variant: str, model: dict | None = None, **data) -> TrainConfig:
    raw = {k: (dict(v) if isinstance(v, dict) else v) for k, v in TINY_CONFIG.items()}
    raw["model"].update(variant=variant, **(model or {}))
    raw["data"].update(data)
    return TrainConfig.from_dict(raw)


def make_checkpoint(path: Path, variant: str, demos: Path | None = None, *, seed: int = 0,
                    model: dict | None = None, carry: bool = True, **data) -> Path:
    """A checkpoint of ``variant`` with random weights (``model``: model settings over the tiny ones); with
    ``demos`` its data summary names that file's validation split and, with ``carry``, it carries what a finished
    training run carries (held-out frames, the goal threshold calibrated on that split); ``carry=False`` writes a
    checkpoint as versions before those keys wrote them (the export then reads the demo files)."""
    cfg = tiny_config(variant, model, **data)
    torch.manual_seed(seed)
    if demos is not None:
        store = DemoStore.load([demos], cfg.data)
        stats, summary = NormStats.from_store(store), store.summary()
        dims = {"proprio_dim": store.proprio_dim, "action_dim": store.action_dim,
                "privileged_dim": store.privileged_dim, "image_size_px": cfg.data.image_size_px}
    else:
        rng = np.random.default_rng(seed)
        stats = NormStats(rng.normal(0, 0.5, 8).astype(np.float32), rng.uniform(0.1, 0.5, 8).astype(np.float32),
                          rng.normal(0, 0.5, 8).astype(np.float32), rng.uniform(0.1, 0.5, 8).astype(np.float32))
        summary = {"files": [], "demos": 0, "frames": 0, "valid_demo_names": []}
        dims = {"proprio_dim": 8, "action_dim": 8, "privileged_dim": 13, "image_size_px": cfg.data.image_size_px}
    policy = build_policy(cfg, dims)
    with torch.no_grad():  # move the hypernetworks off their near-template start so theta depends on the inputs
        for name, p in policy.named_parameters():
            if name.endswith("steps"):
                p.fill_(0.05)
            elif "heads" in name and name.endswith("weight"):
                p.normal_(0.0, 0.05)
    carried = {}
    if demos is not None and carry:
        carried = {"robot": "panda", "held_out_frames": held_out_payload(store),
                   "goal_calibration": calibrate_goal(policy, store, joints=7)}
    save_checkpoint(path, {"config": cfg.to_dict(), "variant": variant, "seed": seed,
                           "state_dict": policy.state_dict(), "norm_stats": stats.to_dict(), "dims": dims,
                           "data_summary": summary, "progress": {"stage": 3, "epoch": 0, "step": 0}, **carried})
    return path


def load_data_config(path: Path) -> DataConfig:
    return TrainConfig.from_dict(torch.load(path, weights_only=True)["config"]).data
