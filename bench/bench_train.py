"""Training throughput per variant on this machine: samples/s of each stage's optimiser step (median, p99).

    python bench/bench_train.py [--steps 30] [--batch 256] [--threads 2] [--compile] [--compile-whole] [--no-pretrain]
    python bench/bench_train.py --augmentation [--steps 15] [--batch 256] [--threads 2]

Stage (a) encodes images (64x64, three per sample), stage (b) runs on cached latents. Default model sizes from
config/train/default.yaml. The GCBC baseline in the same run is the reference for the ratios (budget: the
hypernetwork variants' policy-stage step at most 4x GCBC's). ``--compile`` also times the HyPoGen variants with their
refinement block compiled (``optim.compile_hypernet``); ``--compile-whole`` times the full variant with the whole
hypernetwork forward compiled, its backward with it (minutes to compile on 2 cores, once per batch size and grad
mode, so the trainer does not use it). Compiles are reported, not timed in the step. The load average is printed
before and after: on a shared machine, compare the ratios within one run.
``--augmentation`` times instead the pretraining step (full variant) with the camera augmentation of each recipe of
:data:`AUGMENTATION_RECIPES` against none in the same run, and the JPEG round trip (OpenCV, quality 60) of the
frames one such step encodes, the cost a JPEG augmentation would add.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from hypergoal.training.config import TrainConfig, load_train_config
from hypergoal.training.models.config import VARIANTS, ModelConfig
from hypergoal.training.models.policy import GoalPolicy, count_parameters
from hypergoal.training.objective import Objective

PROPRIO, ACTION, PRIVILEGED = 8, 8, 13
#: the recipes whose camera augmentation --augmentation times, against none
AUGMENTATION_RECIPES = ("task_chunk8_sharp_aug.yaml", "task_chunk8_sharp_aug_strong.yaml")


def batch(stage: str, b: int, cfg) -> dict[str, torch.Tensor]:
    s = cfg.data.image_size_px
    out = {"proprio_prev": torch.randn(b, PROPRIO), "proprio_cur": torch.randn(b, PROPRIO),
           "actions": torch.randn(b, cfg.data.chunk, ACTION), "privileged": torch.randn(b, PRIVILEGED)}
    for k in ("prev", "cur", "next", "goal"):
        if stage == "policy":
            out[f"z_{k}"] = torch.randn(b, cfg.model.latent_dim)
        else:
            out[f"image_{k}"] = torch.randint(0, 255, (b, s, s, 3), dtype=torch.uint8)
    return out


def time_steps(objective: Objective, stage: str, data: dict, steps: int, cpu_s: list | None = None) -> np.ndarray:
    """Wall-clock seconds of each step after 3 warm-up steps; ``cpu_s`` collects this process's CPU seconds of each
    (all threads), which another process on the same cores inflates less than the wall clock."""
    params = [p for p in objective.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=1e-4)
    times = []
    for i in range(steps + 3):
        t0, c0 = time.perf_counter(), time.process_time()
        loss = objective(data, stage)["total"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if i >= 3:
            times.append(time.perf_counter() - t0)
            if cpu_s is not None:
                cpu_s.append(time.process_time() - c0)
    return np.array(times)


def augmentation_objective(policy: GoalPolicy, cfg) -> Objective:
    """The pretraining objective with ``cfg``'s camera augmentation, as the trainer builds it."""
    return Objective(policy, cfg.losses, (torch.zeros(PRIVILEGED), torch.ones(PRIVILEGED)), cfg.augment_pad_px,
                     cfg.augment_brightness, cfg.augment_pixel_noise_std, contrast=cfg.augment_contrast,
                     white_balance=cfg.augment_white_balance, blur_sigma_px=cfg.augment_blur_sigma_px)


def bench_augmentation(args) -> None:
    """Pretraining step time per recipe's augmentation vs none, same policy and batch, and the JPEG round trip."""
    import cv2

    from hypergoal.config import config_path

    base = load_train_config(config_path(f"train/{AUGMENTATION_RECIPES[0]}"))
    policy = GoalPolicy(base.model, proprio_dim=PROPRIO, action_dim=ACTION, chunk=base.data.chunk,
                        privileged_dim=PRIVILEGED)
    data = batch("pretrain", args.batch, base)
    data.pop("image_prev")
    none = TrainConfig.from_dict({**base.to_dict(), "augment_pad_px": 0, "augment_brightness": 0,
                                  "augment_pixel_noise_std": 0})
    rows = {"none": time_steps(augmentation_objective(policy, none).train(), "pretrain", data, args.steps)}
    for recipe in AUGMENTATION_RECIPES:
        cfg = load_train_config(config_path(f"train/{recipe}"))
        rows[recipe] = time_steps(augmentation_objective(policy, cfg).train(), "pretrain", data, args.steps)
    ref = np.median(rows["none"])
    for name, t in rows.items():
        print(f"pretrain step, augmentation of {name:36s} median {np.median(t) * 1e3:7.1f} ms  p99 "
              f"{np.percentile(t, 99) * 1e3:7.1f} ms  {np.median(t) / ref:.2f}x none", flush=True)
    frames = torch.cat([data["image_cur"], data["image_next"][:args.batch // 4], data["image_goal"][:args.batch // 4]])
    times = []
    for _ in range(max(3, args.steps // 3)):
        t0 = time.perf_counter()
        for frame in frames.numpy():
            _, encoded = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, 60])
            cv2.imdecode(encoded, cv2.IMREAD_COLOR)
        times.append(time.perf_counter() - t0)
    print(f"JPEG round trip of the step's {len(frames)} frames (cv2, quality 60): median "
          f"{np.median(times) * 1e3:.1f} ms, {np.median(times) / ref:.2f}x the unaugmented step")
    jpeg_artefacts(base.data.image_size_px)


def jpeg_artefacts(size_px: int, quality: int = 30) -> None:
    """The mean absolute change [0-255 units] JPEG at ``quality`` (the strong level's lowest) makes to the encoder's
    image of the example goals (real 128 px renders): compressed at the camera's resolution then resized, as the
    evaluation does it, and compressed at the encoder's ``size_px``, as a training augmentation would; against the
    augmented pixel noise of the strong recipe (sigma 8: 8 sqrt(2/pi))."""
    import glob

    import cv2

    def jpeg(frame: np.ndarray) -> np.ndarray:
        _, encoded = cv2.imencode(".jpg", np.ascontiguousarray(frame), [cv2.IMWRITE_JPEG_QUALITY, quality])
        return cv2.imdecode(encoded, cv2.IMREAD_COLOR)

    def small(frame: np.ndarray) -> np.ndarray:
        return cv2.resize(frame, (size_px, size_px), interpolation=cv2.INTER_AREA)

    root = Path(__file__).resolve().parents[1]
    frames = [cv2.imread(f) for f in sorted(glob.glob(str(root / "examples" / "**" / "goal.png"), recursive=True))]
    eval_path = np.mean([np.abs(small(jpeg(f)).astype(float) - small(f)).mean() for f in frames])
    at_encoder = np.mean([np.abs(jpeg(small(f)).astype(float) - small(f)).mean() for f in frames])
    print(f"JPEG quality {quality} on {len(frames)} example goals, mean |change| at {size_px} px: compressed at the "
          f"camera then resized {eval_path:.1f}, compressed at {size_px} px {at_encoder:.1f}; pixel noise sigma 8: "
          f"{8 * np.sqrt(2 / np.pi):.1f} (0-255 units)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--compile", action="store_true", help="also time full and goal with the block compiled")
    p.add_argument("--compile-whole", action="store_true", help="also time full with the whole hypernetwork compiled")
    p.add_argument("--no-pretrain", action="store_true", help="skip the encoder-pretraining row")
    p.add_argument("--augmentation", action="store_true",
                   help="time the pretraining step with each recipe's camera augmentation against none instead")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    if args.augmentation:
        return bench_augmentation(args)
    cfg = load_train_config()
    rows, cpu = {}, {}
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) at the start, {os.cpu_count()} cores", flush=True)
    runs = [("policy", v, "") for v in VARIANTS] + ([] if args.no_pretrain else [("pretrain", "full", "")])
    if args.compile:
        runs += [("policy", v, "compile") for v in ("full", "goal")]
    if args.compile_whole:
        runs.append(("policy", "full", "compile-whole"))
    for stage, variant, compiled in runs:
        model_cfg = ModelConfig.from_dict({**cfg.model.to_dict(), "variant": variant})
        policy = GoalPolicy(model_cfg, proprio_dim=PROPRIO, action_dim=ACTION, chunk=cfg.data.chunk,
                            privileged_dim=PRIVILEGED)
        name = f"{variant}+{compiled}" if compiled else variant
        if compiled == "compile":
            policy.hyper.compile_blocks()
        elif compiled == "compile-whole":
            policy.hyper.forward = torch.compile(policy.hyper.forward, dynamic=False)
        objective = Objective(policy, cfg.losses, (torch.zeros(PRIVILEGED), torch.ones(PRIVILEGED)),
                              cfg.augment_pad_px)
        data = batch(stage, args.batch, cfg)
        if stage == "pretrain":
            data.pop("image_prev")
        started = time.perf_counter()
        cpu_s: list[float] = []
        t = time_steps(objective, stage, data, args.steps, cpu_s)
        rows[(stage, name)], cpu[(stage, name)] = t, np.median(cpu_s)
        if compiled:
            print(f"(compile and warm-up of {name}: {time.perf_counter() - started - t.sum():.0f} s)")
        print(f"{stage:8s} {name:22s} params {count_parameters(policy) / 1e6:5.2f} M  step median "
              f"{np.median(t) * 1e3:7.1f} ms  p99 {np.percentile(t, 99) * 1e3:7.1f} ms  "
              f"{args.batch / np.median(t):8.0f} samples/s  cpu median {cpu[(stage, name)] * 1e3:7.1f} ms", flush=True)
    ref = np.median(rows[("policy", "gcbc")])
    for stage, name in rows:
        if stage == "policy":
            print(f"policy stage, {name} vs gcbc: {np.median(rows[(stage, name)]) / ref:.2f}x the step time, "
                  f"{cpu[(stage, name)] / cpu[('policy', 'gcbc')]:.2f}x its CPU time")
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) at the end")


if __name__ == "__main__":
    main()
