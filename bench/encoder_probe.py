"""How precisely a checkpoint's frozen latent locates the objects: a linear probe, in millimetres.

    python bench/encoder_probe.py runs/pick_place_gcbcmiss/model.pt data/pick_place_d2.hdf5 [--demos 200]

Encodes every ``--stride``-th frame of the first ``--demos`` demos, fits a ridge regression latent (Z,) -> the first
object's (x, y) and the hand's (x, y, z) [m] on the first 80 % of the demos and reports the mean absolute error on the
other 20 % (whole demos held out), split into frames where the object rests on the table (of those, the demos' first
frames, the arm at home and nothing hiding the object) and frames where it is lifted. The policy reads the same latent, so a position the probe cannot recover to within a finger's margin is one
the policy must guess. Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json

import h5py
import numpy as np
import torch

from hypergoal.sim_bridge.constants import CUBE_HALF_M
from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.training.data import preprocess_frames
from hypergoal.evaluation.rollout import TorchAgent

REST_HEIGHT_M = CUBE_HALF_M + 0.005  # object centre below this height [m]: resting on the table
RIDGE = 1e-3            # ridge penalty of the probe, on standardised-free latents (LayerNorm keeps them O(1))
TRAIN_FRACTION = 0.8


def encode_demos(agent: TorchAgent, path: str, demos: int, stride: int) -> tuple[np.ndarray, ...]:
    """(latents (N, Z), targets (N, 5) [m]: object x, y, hand x, y, z; object height (N,) [m]; demo index (N,);
    first frame of its demo (N,) bool)."""
    latents, targets, heights, demo_ids, firsts = [], [], [], [], []
    with h5py.File(path, "r") as f:
        names = sorted(f["data"], key=lambda n: int(n.split("_")[-1]))[:demos]
        for i, name in enumerate(names):
            obs = f["data"][name]["obs"]
            idx = np.arange(0, obs["agentview_image"].shape[0], stride)
            images = obs["agentview_image"][idx]
            with torch.no_grad():
                z = agent.policy.encode(torch.from_numpy(preprocess_frames(images, agent.cfg.data))).numpy()
            objects = obs["object_pos"][idx]
            latents.append(z)
            targets.append(np.concatenate([objects[:, :2], obs["eef_pos"][idx]], axis=1))
            heights.append(objects[:, 2])
            demo_ids.append(np.full(len(idx), i))
            firsts.append(idx == 0)
    return tuple(np.concatenate(a) for a in (latents, targets, heights, demo_ids, firsts))


def probe(latents: np.ndarray, targets: np.ndarray, train: np.ndarray) -> np.ndarray:
    """Ridge fit on the ``train`` rows, predictions for every row: (N, 5) [m]."""
    x = np.c_[latents, np.ones(len(latents))]
    xt = x[train]
    weights = np.linalg.solve(xt.T @ xt + RIDGE * np.eye(x.shape[1]), xt.T @ targets[train])
    return x @ weights


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("demos_file")
    parser.add_argument("--demos", type=int, default=200, help="demos to read (default 200)")
    parser.add_argument("--stride", type=int, default=6, help="every k-th frame (default 6)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    agent = TorchAgent(load_checkpoint(args.checkpoint))
    latents, targets, heights, demo_ids, firsts = encode_demos(agent, args.demos_file, args.demos, args.stride)
    train = demo_ids < int(TRAIN_FRACTION * (demo_ids.max() + 1))
    error_mm = np.abs(probe(latents, targets, train) - targets) * 1000.0
    test = ~train
    rest = test & (heights < REST_HEIGHT_M)
    lifted = test & ~rest
    start = test & firsts  # the arm at home: nothing between the camera and the object

    def mae(rows: np.ndarray, cols: slice) -> list[float]:
        return [round(float(v), 1) for v in error_mm[rows][:, cols].mean(axis=0)] if rows.any() else []

    print(json.dumps({"checkpoint": args.checkpoint, "demos_file": args.demos_file,
                      "frames": {"train": int(train.sum()), "test_rest": int(rest.sum()),
                                 "test_lifted": int(lifted.sum()), "test_start": int(start.sum())},
                      "object_xy_mae_mm": {"rest": mae(rest, slice(0, 2)), "start": mae(start, slice(0, 2)),
                                           "lifted": mae(lifted, slice(0, 2))},
                      "hand_xyz_mae_mm": mae(test, slice(2, 5)),
                      "target_std_mm": [round(float(v), 1) for v in targets.std(axis=0) * 1000.0]}))


if __name__ == "__main__":
    main()
