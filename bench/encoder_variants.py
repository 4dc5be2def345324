"""Encoder architectures compared on what d2 needs: the resting cube's position, in millimetres.

    python bench/encoder_variants.py [--channels 16] [--keypoints 32] [--steps 1200] [--image-size-px 64] [--deep]
        [--keypoint-temperature 1] [--cube-weight 1]

Trains an encoder + linear head on the privileged state alone (hand, objects, grasp; standardised MSE) from every
second frame of the first 200 demos of ``--demos-file``, demos 0-159 for training and 160-199 held out, for a fixed
step budget (batch 128, AdamW, one-cycle lr 1e-3), then prints one JSON line: wall time, final training loss and the
held-out mean absolute error of the cube (x, y) at rest / lifted and of the hand (x, y, z) [mm], and how many
keypoints sit on one spot (over half their softmax mass within one feature cell of the peak). ``--deep`` swaps the
three-conv ConvEncoder for five convolutions (dilated, receptive field ~29 px) with a learnable keypoint temperature.
A comparison, not a training recipe: the shipped encoders come from hypergoal-train's pretraining stage.
"""

from __future__ import annotations

import argparse
import json
import time

import h5py
import numpy as np
import torch
from torch import nn

from encoder_probe import REST_HEIGHT_M  # bench/ is on the path when run as python bench/encoder_variants.py
from hypergoal.training.data import DataConfig, preprocess_frames
from hypergoal.training.modules.encoders import ConvEncoder, SpatialSoftmax, to_float_image

LATENT_DIM = 64
TRAIN_DEMOS, ALL_DEMOS = 160, 200
BATCH, LR = 128, 1e-3


class DeepEncoder(nn.Module):
    """(B, 3, S, S) in [0, 1] -> (B, 64): five convolutions, keypoints with a learnable temperature, pooled features."""

    def __init__(self, channels: int, keypoints: int):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(3, channels, 5, stride=2, padding=2), nn.SiLU(),
            nn.Conv2d(channels, channels, 3, padding=1), nn.SiLU(),
            nn.Conv2d(channels, channels, 3, padding=2, dilation=2), nn.SiLU(),
            nn.Conv2d(channels, channels, 3, padding=4, dilation=4), nn.SiLU(),
            nn.Conv2d(channels, keypoints, 3, padding=1))
        self.log_temperature = nn.Parameter(torch.zeros(1))
        self.keypoints = SpatialSoftmax()
        self.head = nn.Linear(3 * keypoints, LATENT_DIM)
        self.norm = nn.LayerNorm(LATENT_DIM)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        features = self.net(image)
        sharp = self.keypoints(features * self.log_temperature.exp())
        return self.norm(self.head(torch.cat([sharp, features.mean(dim=(2, 3))], dim=-1)))


def peak_mass(encoder: ConvEncoder, images: torch.Tensor) -> np.ndarray:
    """(K,) mean softmax mass within one feature cell of each keypoint's peak over ``images`` (B, 3, S, S):
    1 for a keypoint on one spot, ~9/(H*W) for one spread over the whole map."""
    with torch.no_grad():
        logits = encoder.keypoint_logits(encoder.net(images))
    b, k, h, w = logits.shape
    weights = torch.softmax(logits.flatten(2), -1).view(b * k, 1, h, w)
    near_peak = nn.functional.avg_pool2d(weights, 3, stride=1, padding=1, count_include_pad=True) * 9
    return near_peak.flatten(1).max(-1).values.view(b, k).mean(0).numpy()


def load(path: str, cfg: DataConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(images (N, S, S, 3) uint8, privileged (N, 13): hand xyz, 3 objects xyz, grasp [m], demo index (N,))."""
    images, targets, demo_ids = [], [], []
    with h5py.File(path, "r") as f:
        for i in range(ALL_DEMOS):
            obs = f["data"][f"demo_{i}"]["obs"]
            idx = np.arange(0, obs["agentview_image"].shape[0], 2)
            images.append(preprocess_frames(obs["agentview_image"][idx], cfg))
            targets.append(np.concatenate([obs["eef_pos"][idx], obs["object_pos"][idx], obs["grasp"][idx]], axis=1))
            demo_ids.append(np.full(len(idx), i))
    return tuple(np.concatenate(a) for a in (images, targets, demo_ids))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--demos-file", default="data/pick_place_d2.hdf5")
    p.add_argument("--channels", type=int, default=16)
    p.add_argument("--keypoints", type=int, default=32)
    p.add_argument("--steps", type=int, default=1200)
    p.add_argument("--image-size-px", type=int, default=64)
    p.add_argument("--deep", action="store_true")
    p.add_argument("--cube-weight", type=float, default=1.0, help="loss weight of the cube's x and y")
    p.add_argument("--keypoint-temperature", type=float, help="initial learned softmax gain of ConvEncoder")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    images, targets, demo_ids = load(args.demos_file, DataConfig(image_size_px=args.image_size_px))
    train, test = np.where(demo_ids < TRAIN_DEMOS)[0], np.where(demo_ids >= TRAIN_DEMOS)[0]
    mean, std = targets[train].mean(0), targets[train].std(0) + 1e-6
    encoder = (DeepEncoder(args.channels, args.keypoints) if args.deep
               else ConvEncoder(LATENT_DIM, args.channels, args.keypoints, args.keypoint_temperature))
    head = nn.Linear(LATENT_DIM, targets.shape[1])
    params = [*encoder.parameters(), *head.parameters()]
    optimiser = torch.optim.AdamW(params, LR)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, LR, total_steps=args.steps,
                                                   pct_start=max(0.05, 2.0 / args.steps))
    weights = torch.ones(targets.shape[1])
    weights[3:5] = args.cube_weight  # object 0 (the cube), x and y
    x, y = torch.from_numpy(images), torch.from_numpy((targets - mean) / std).float()
    generator = torch.Generator().manual_seed(0)
    start = time.monotonic()
    for _ in range(args.steps):
        batch = torch.from_numpy(train[torch.randint(len(train), (BATCH,), generator=generator).numpy()])
        loss = (((head(encoder(to_float_image(x[batch]))) - y[batch]) ** 2) * weights).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        schedule.step()
    with torch.no_grad():
        pred = torch.cat([head(encoder(to_float_image(x[test[i:i + 512]]))) for i in range(0, len(test), 512)])
    error_mm = np.abs(pred.numpy() * std + mean - targets[test]) * 1000.0
    mass = None if args.deep else peak_mass(encoder, to_float_image(x[test[::10]]))
    rest = targets[test][:, 5] < REST_HEIGHT_M   # the cube's height (object 0, z)

    def mae(rows: np.ndarray, cols: slice) -> list[float]:
        return [round(float(v), 1) for v in error_mm[rows][:, cols].mean(axis=0)]

    print(json.dumps({"encoder": "deep" if args.deep else "conv", "channels": args.channels,
                      "keypoints": args.keypoints, "image_size_px": args.image_size_px, "steps": args.steps,
                      "seconds": round(time.monotonic() - start), "train_loss": round(float(loss.detach()), 3),
                      "cube_weight": args.cube_weight,
                      "cube_xy_mae_mm": {"rest": mae(rest, slice(3, 5)), "lifted": mae(~rest, slice(3, 5))},
                      "hand_xyz_mae_mm": mae(np.ones(len(test), bool), slice(0, 3)),
                      "keypoints_on_one_spot": None if mass is None else int((mass > 0.5).sum()),
                      "keypoint_temperature": None if mass is None else round(float(
                          getattr(encoder, "log_keypoint_temperature", torch.zeros(())).exp()), 2)}))


if __name__ == "__main__":
    main()
