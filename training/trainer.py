"""The staged trainer: (a) encoder pretraining, (b) policy on cached latents, (c) optional fine-tuning.

Every dataset is checked against the target arm before anything is loaded or trained (training/data_checks.py).
The loop of each stage reads top to bottom: batch -> losses -> step -> (per epoch) validate -> log -> checkpoint.
At the end the goal threshold is calibrated on the validation demos and carried by the checkpoint.
Runs unchanged under ``torchrun`` (DistributedDataParallel, gloo): each rank draws its own batches, gradients
are averaged, rank 0 validates and writes checkpoints.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import h5py
import numpy as np
import torch
from torch import distributed as dist
from torch import nn

from hypergoal.errors import ConfigError
from hypergoal.robot import load_robot
from hypergoal.training.checkpoint import load_checkpoint, pack_held_out, save_checkpoint
from hypergoal.training.config import TrainConfig
from hypergoal.training.data import DataError, DemoStore, NormStats, iterate_split, preprocess_frames
from hypergoal.training.data_checks import check_datasets
from hypergoal.training.goal_threshold import CALIBRATION_DEMOS, HeldOutDemo, calibrate, describe, spread
from hypergoal.training.models.policy import GoalPolicy
from hypergoal.training.modules.hypernet import HyPoGen
from hypergoal.training.objective import STAGES, Objective

LATENT_BATCH = 512
# Privileged targets are divided by their std; dimensions that barely move (a plate's height) would otherwise
# turn millimetres into huge normalised errors. In metres for positions, and far below a grasp flag's std.
PRIVILEGED_SCALE_FLOOR = 0.01


@dataclass
class Progress:
    """Where training stands: ``stage`` index into STAGES, epochs completed in it, optimiser steps in all."""

    stage: int = 0
    epoch: int = 0
    step: int = 0
    history: list[dict[str, Any]] = field(default_factory=list)


def build_policy(cfg: TrainConfig, store_dims: dict[str, int]) -> GoalPolicy:
    return GoalPolicy(cfg.model, proprio_dim=store_dims["proprio_dim"], action_dim=store_dims["action_dim"],
                      chunk=cfg.data.chunk, privileged_dim=store_dims["privileged_dim"])


def held_out_payload(store: DemoStore) -> list[dict[str, Any]]:
    """The store's held-out validation frames with their proprioception, as checkpoint values."""
    return [pack_held_out(store.demo_names[h.demo], h.images, store.proprio[store.demo_start[h.demo] + h.frames])
            for h in store.held_out_frames]


def _calibration_demos(store: DemoStore, indices: list[int]) -> Iterator[HeldOutDemo]:
    """The validation demos ``indices`` of ``store`` one at a time, their frames read again from the files at the
    camera's resolution (the perturbed calibration degrades the frames the camera gives)."""
    for index in indices:
        frames = slice(store.demo_start[index], store.demo_start[index] + store.demo_length[index])
        file, _, demo = store.demo_names[index].rpartition(":")
        with h5py.File(file, "r") as f:
            images = f["data"][demo]["obs"][store.cfg.image_key][()]
        yield HeldOutDemo(store.demo_names[index], images, store.proprio[frames],
                          None if store.success is None else store.success[frames])


@torch.no_grad()
def calibrate_goal(policy: GoalPolicy, store: DemoStore, joints: int) -> dict[str, Any] | None:
    """epsilon on up to CALIBRATION_DEMOS validation demos spread over the split (training/goal_threshold.py):
    camera frames, clean and degraded at the evaluation levels, through the training image pipeline into
    ``policy``'s encoder -- the pixels the exported encoder computes from the camera's. None without validation
    demos or without goal and non-goal frames among them."""
    policy.eval()
    indices = spread(list(np.flatnonzero(store.is_valid)), CALIBRATION_DEMOS)

    def encode(images: np.ndarray) -> np.ndarray:
        return policy.encode(torch.from_numpy(preprocess_frames(images, store.cfg))).numpy()

    try:
        return calibrate(encode, _calibration_demos(store, indices), joints)
    except OSError as err:
        raise DataError(f"cannot read the validation demos again for the goal calibration ({err}); keep the --data "
                        f"files in place until training ends.") from err


class Trainer:
    def __init__(self, cfg: TrainConfig, data_paths: list[Path], out: Path, *, seed: int = 0, resume: bool = False,
                 max_steps: int | None = None, progress_bar: bool = True, encoder_from: Path | None = None,
                 keep_pretraining: bool = False, robot: str = "panda"):
        self.cfg, self.out, self.seed, self.max_steps = cfg, out, seed, max_steps
        self.robot = load_robot(robot)
        check_datasets(data_paths, cfg.data, self.robot)
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        if self.world > 1 and not dist.is_initialized():
            dist.init_process_group("gloo")
        torch.set_num_threads(max(1, cfg.threads // self.world))
        torch.manual_seed(seed + self.rank)
        self.rng = np.random.default_rng([seed, self.rank])
        self.store = DemoStore.load(data_paths, cfg.data)
        self.stats = NormStats.from_store(self.store)
        self.held_out = held_out_payload(self.store)
        self.goal_calibration: dict[str, Any] | None = None
        self.dims = {"proprio_dim": self.store.proprio_dim, "action_dim": self.store.action_dim,
                     "privileged_dim": self.store.privileged_dim, "image_size_px": cfg.data.image_size_px}
        self.policy = build_policy(cfg, self.dims)
        if cfg.optim.compile_hypernet and isinstance(getattr(self.policy, "hyper", None), HyPoGen):
            self.policy.hyper.compile_blocks()
        self.privileged_stats = None
        if self.store.privileged is not None:
            train = self.store.privileged[self.store.split_frames("train")]
            self.privileged_stats = (torch.from_numpy(train.mean(0).astype(np.float32)), torch.from_numpy(
                np.maximum(train.std(0), PRIVILEGED_SCALE_FLOOR).astype(np.float32)))
        weights = cfg.losses.privileged_weights
        if weights is not None and len(weights) != self.store.privileged_dim:
            raise ConfigError(f"losses.privileged_weights has {len(weights)} weights but the demos' privileged "
                              f"state ({', '.join(cfg.data.privileged_keys)}) has {self.store.privileged_dim} "
                              f"dimensions; give one weight per dimension.")
        self.objective = Objective(self.policy, cfg.losses, self.privileged_stats, cfg.augment_pad_px,
                                   cfg.augment_brightness, cfg.augment_pixel_noise_std,
                                   contrast=cfg.augment_contrast, white_balance=cfg.augment_white_balance,
                                   blur_sigma_px=cfg.augment_blur_sigma_px)
        self.progress = Progress()
        self._resume_state: dict[str, Any] | None = None
        self.progress_bar = progress_bar and self.rank == 0
        if resume and out.exists():
            self._load(out)
        elif encoder_from is not None:
            self._adopt_encoder(encoder_from, keep_pretraining)

    def _adopt_encoder(self, path: Path, keep_pretraining: bool = False) -> None:
        """Start from another run's pretrained encoder: stage (a) counts as done (to compare variants on one
        encoder), or with ``keep_pretraining`` it runs the config's pretrain_epochs again from those weights (fresh
        optimiser and learning-rate schedule) -- the adopted epochs stay in the history."""
        flag = "--pretrain-from" if keep_pretraining else "--encoder-from"
        ckpt = load_checkpoint(path)
        if ckpt["progress"]["stage"] < 1:
            raise DataError(f"{flag}: {path} has not finished encoder pretraining; let it run further.")
        prefixes = ("encoder.", "privileged_head.")
        weights = {k: v for k, v in ckpt["state_dict"].items() if k.startswith(prefixes)}
        own = self.policy.state_dict()
        if ({k for k in own if k.startswith(prefixes)} != set(weights)
                or any(own[k].shape != v.shape for k, v in weights.items())):
            raise DataError(f"{flag}: the encoder in {path} has other sizes than this config's; use the same "
                            f"encoder settings (latent_dim, encoder_channels, encoder_keypoints, "
                            f"encoder_keypoint_temperature).")
        self.policy.load_state_dict({**own, **weights})
        self.progress = Progress(stage=0 if keep_pretraining else 1,
                                 history=[{**h, "adopted_from": str(path)} for h in ckpt["history"]
                                          if h["stage"] == "pretrain"])

    # -- checkpoints -----------------------------------------------------------------------------------------------
    def _load(self, path: Path) -> None:
        ckpt = load_checkpoint(path)
        # compared as parsed configs: a setting added since the checkpoint was written reads back as its default,
        # except split_from_masks, which runs started before it existed did not follow: the split check decides
        config = {**ckpt["config"], "data": {"split_from_masks": self.cfg.data.split_from_masks,
                                             **ckpt["config"].get("data", {})}}
        if TrainConfig.from_dict(config).to_dict() != self.cfg.to_dict():
            raise DataError(f"--resume: {path} was trained with another config; resume with the same --config "
                            f"and --variant, or choose another --out.")
        if any(k.startswith("hyper.blocks.") for k in ckpt["state_dict"]):
            raise DataError(f"--resume: {path} stores the hypernetwork block by block, as versions before the "
                            f"stacked HyPoGen did, and its optimiser state cannot be carried over; it still "
                            f"exports and runs, but train again without --resume (or with another --out).")
        self._check_same_split(path, ckpt.get("data_summary", {}).get("valid_demo_names", []))
        self.policy.load_state_dict(ckpt["state_dict"])
        p = ckpt["progress"]
        self.progress = Progress(p["stage"], p["epoch"], p["step"], list(ckpt["history"]))
        self._resume_state = {"optimizer": ckpt["optimizer"], "scheduler": ckpt["scheduler"]}
        torch.set_rng_state(ckpt["rng"]["torch"])
        self.rng.bit_generator.state = ckpt["rng"]["numpy"]

    def _check_same_split(self, path: Path, valid_names: list[str]) -> None:
        """--resume continues on the validation split the run started with (names as "file:demo_K")."""
        def absolute(name: str) -> str:
            file, _, demo = name.rpartition(":")
            return f"{Path(file).resolve()}:{demo}"

        then = sorted(absolute(n) for n in valid_names)
        now = sorted(n for n, v in zip(self.store.demo_names, self.store.is_valid) if v)
        if then != now:
            raise DataError(f"--resume: {path} was started on another validation split ({len(then)} valid demos, "
                            f"now {len(now)}); resume with the same --data files and data settings "
                            f"(data.split_from_masks: false gives the valid_fraction split that runs started "
                            f"before split masks were honoured used).")

    def _save(self, optimizer, scheduler) -> None:
        if self.rank != 0:
            return
        p = self.progress
        finished = {"goal_calibration": self.goal_calibration} if p.stage >= len(STAGES) else {}
        save_checkpoint(self.out, {
            "config": self.cfg.to_dict(), "variant": self.cfg.model.variant, "seed": self.seed,
            "state_dict": self.policy.state_dict(), "norm_stats": self.stats.to_dict(),
            "dims": self.dims, "data_summary": self.store.summary(), "robot": self.robot.name,
            "held_out_frames": self.held_out, **finished,
            "progress": {"stage": p.stage, "epoch": p.epoch, "step": p.step}, "history": p.history,
            "optimizer": optimizer.state_dict() if optimizer else {}, "scheduler": scheduler.state_dict()
            if scheduler else {}, "rng": {"torch": torch.get_rng_state(), "numpy": self.rng.bit_generator.state}})

    # -- batches ---------------------------------------------------------------------------------------------------
    def _tensors(self, batch: dict[str, np.ndarray], stage: str, latents: torch.Tensor | None) -> dict:
        out = {k: torch.from_numpy(batch[k]) for k in ("proprio_prev", "proprio_cur", "actions")}
        if "privileged" in batch and stage == "pretrain":
            out["privileged"] = torch.from_numpy(batch["privileged"])
        # encoder pretraining on privileged state does not look at frame t-1
        keys = ("cur", "next", "goal") if "privileged" in out else ("prev", "cur", "next", "goal")
        for key in keys:
            idx = batch[f"idx_{key}"]
            if stage == "policy":
                out[f"z_{key}"] = latents[torch.from_numpy(idx)]
            else:
                out[f"image_{key}"] = torch.from_numpy(self.store.images[idx])
        return out

    @torch.no_grad()
    def _cache_latents(self) -> torch.Tensor:
        self.policy.eval()
        images = self.store.images
        chunks = [self.policy.encode(torch.from_numpy(images[i:i + LATENT_BATCH]))
                  for i in range(0, len(images), LATENT_BATCH)]
        return torch.cat(chunks)

    def _parameters(self, stage: str) -> list[nn.Parameter]:
        if stage == "finetune":
            return list(self.policy.parameters())
        encoder = {id(p) for m in (self.policy.encoder, self.policy.privileged_head) if m is not None
                   for p in m.parameters()}
        if stage == "policy":
            return [p for p in self.policy.parameters() if id(p) not in encoder]
        if self.store.privileged is None:  # self-supervised path: the action loss trains everything
            return list(self.policy.parameters())
        extra = [self.policy.dynamics, self.policy.privileged_head]
        return [p for m in [self.policy.encoder, *extra] if m is not None for p in m.parameters()]

    # -- the loop ----------------------------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        epochs = {"pretrain": self.cfg.stages.pretrain_epochs, "policy": self.cfg.stages.policy_epochs,
                  "finetune": self.cfg.stages.finetune_epochs}
        model = self.objective
        if self.world > 1:
            model = nn.parallel.DistributedDataParallel(self.objective, find_unused_parameters=True)
        started = time.monotonic()
        for index, stage in enumerate(STAGES):
            if index < self.progress.stage or epochs[stage] == 0:
                continue
            if index > self.progress.stage:
                self.progress.stage, self.progress.epoch = index, 0
                self._resume_state = None
            latents = self._cache_latents() if stage == "policy" else None
            self._run_stage(model, stage, epochs[stage], latents)
        self.progress.stage = len(STAGES)
        if self.rank == 0:
            self.goal_calibration = self.calibrate_goal()
        self._save(None, None)
        return self.summary(time.monotonic() - started)

    def calibrate_goal(self) -> dict[str, Any] | None:
        """The goal threshold on the validation demos (:func:`calibrate_goal`), logged."""
        report = calibrate_goal(self.policy, self.store, self.robot.n_joints)
        if report is None:
            print("goal threshold: not calibrated (no validation demos with goal and non-goal frames); export with "
                  "--epsilon", flush=True)
        else:
            print(f"goal threshold: epsilon {report['epsilon']:.4f} on {report['demos']} validation demos "
                  f"({report['positives']} goal / {report['negatives']} non-goal frames): {describe(report)}",
                  flush=True)
        return report

    def _run_stage(self, model: nn.Module, stage: str, epochs: int, latents: torch.Tensor | None) -> None:
        from tqdm import tqdm

        params = self._parameters(stage)
        optimizer = torch.optim.Adam(params, lr=self.cfg.optim.lr)
        steps_per_epoch = math.ceil(len(self.store.split_frames("train")) / self.cfg.optim.batch_size)
        total_steps = steps_per_epoch * epochs
        if self.max_steps is not None:
            total_steps = min(total_steps, self.max_steps)
        scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=max(1, total_steps))
        if self._resume_state:
            optimizer.load_state_dict(self._resume_state["optimizer"])
            scheduler.load_state_dict(self._resume_state["scheduler"])
        done_steps = scheduler.last_epoch
        for epoch in range(self.progress.epoch, epochs):
            if done_steps >= total_steps:
                break
            model.train()
            sums: dict[str, float] = {}
            seen, t0 = 0, time.monotonic()
            bar = tqdm(total=steps_per_epoch, desc=f"{stage} {epoch + 1}/{epochs}", disable=not self.progress_bar,
                       leave=False)
            for batch in iterate_split(self.store, self.stats, "train", self.cfg.optim.batch_size, self.rng):
                terms = model(self._tensors(batch, stage, latents), stage)
                optimizer.zero_grad(set_to_none=True)
                terms["total"].backward()
                nn.utils.clip_grad_norm_(params, self.cfg.optim.grad_clip)
                optimizer.step()
                scheduler.step()
                n = len(batch["idx_cur"])
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + float(v.detach()) * n
                seen += n
                done_steps += 1
                self.progress.step += 1
                bar.update(1)
                bar.set_postfix(loss=f"{float(terms['total'].detach()):.4f}")
                if done_steps >= total_steps:
                    break
            bar.close()
            seconds = time.monotonic() - t0
            record = {"stage": stage, "epoch": epoch + 1, "seconds": round(seconds, 2),
                      "samples_per_s": round(seen * self.world / max(seconds, 1e-9), 1),
                      "train": {k: v / max(seen, 1) for k, v in sums.items()},
                      "valid": self.validate(stage, latents)}
            self.progress.history.append(record)
            self.progress.epoch = epoch + 1
            self._log(record)
            self._save(optimizer, scheduler)

    @torch.no_grad()
    def validate(self, stage: str, latents: torch.Tensor | None) -> dict[str, float]:
        """Each loss term on held-out demos (fixed goal draws), plus the first action's joint RMSE [rad]."""
        if not self.store.is_valid.any():
            return {}
        self.objective.eval()
        rng = np.random.default_rng(12345)
        sums: dict[str, float] = {}
        seen = 0
        for n_batch, batch in enumerate(iterate_split(self.store, self.stats, "valid", self.cfg.optim.batch_size,
                                                      rng)):
            if n_batch >= self.cfg.val_batches:
                break
            # every stage is judged as a whole policy: latents of all four frames, the action loss included
            eval_stage = "policy" if stage == "policy" else "finetune"
            terms, z, pred = self.objective.evaluate(self._tensors(batch, eval_stage, latents), eval_stage)
            err = self.stats.denormalize_actions(pred[:, 0].numpy()) - \
                self.stats.denormalize_actions(batch["actions"][:, 0])
            terms["joint_rmse_rad_sq"] = torch.tensor(float((err[:, :7] ** 2).mean()))
            if "privileged" in batch and self.policy.privileged_head is not None:
                # mean absolute error of the regressed simulator state, in its own units (metres for positions)
                mean, scale = self.privileged_stats
                guess = (self.policy.privileged_head(z["cur"]) * scale + mean).numpy()
                terms["privileged_mae"] = torch.tensor(float(np.abs(guess - batch["privileged"]).mean()))
            n = len(batch["idx_cur"])
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + float(v) * n
            seen += n
        out = {k: v / max(seen, 1) for k, v in sums.items()}
        out["joint_rmse_rad"] = math.sqrt(out.pop("joint_rmse_rad_sq"))
        return out

    def _log(self, record: dict[str, Any]) -> None:
        if self.rank != 0:
            return
        train = " ".join(f"{k}={v:.4f}" for k, v in record["train"].items())
        valid = " ".join(f"{k}={v:.4f}" for k, v in record["valid"].items())
        print(f"[{record['stage']} {record['epoch']}] {record['samples_per_s']:.0f} samples/s  train {train}  "
              f"| valid {valid}", flush=True)

    def summary(self, seconds: float) -> dict[str, Any]:
        last = self.progress.history[-1] if self.progress.history else {}
        speed = {}
        for rec in self.progress.history:
            speed.setdefault(rec["stage"], []).append(rec["samples_per_s"])
        return {"out": str(self.out), "variant": self.cfg.model.variant, "steps": self.progress.step,
                "seconds": round(seconds, 1), "epochs": len(self.progress.history),
                "samples_per_s": {k: float(np.median(v)) for k, v in speed.items()},
                "valid": last.get("valid", {}), "goal_calibration": self.goal_calibration,
                "data": {k: v for k, v in self.store.summary().items() if k not in ("valid_demo_names", "env_kwargs")}}
