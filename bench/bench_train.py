"""Training throughput per variant on this machine: samples/s of each stage's optimiser step (median, p99).

    python bench/bench_train.py [--steps 30] [--batch 256] [--threads 2] [--compile]

Stage (a) encodes images (64x64, three per sample), stage (b) runs on cached latents. Default model sizes from
config/train/default.yaml. The GCBC baseline in the same run is the reference for the ratios (budget: the
hypernetwork variants' policy-stage step at most 4x GCBC's). ``--compile`` also times the HyPoGen variants with their
refinement block compiled (``optim.compile_hypernet``); the compile itself is reported, not timed in the step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from hypergoal.training.config import load_train_config
from hypergoal.training.models.config import VARIANTS, ModelConfig
from hypergoal.training.models.policy import GoalPolicy, count_parameters
from hypergoal.training.objective import Objective

PROPRIO, ACTION, PRIVILEGED = 8, 8, 13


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


def time_steps(objective: Objective, stage: str, data: dict, steps: int) -> np.ndarray:
    params = [p for p in objective.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=1e-4)
    times = []
    for i in range(steps + 3):
        t0 = time.perf_counter()
        loss = objective(data, stage)["total"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if i >= 3:
            times.append(time.perf_counter() - t0)
    return np.array(times)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--compile", action="store_true", help="also time full and goal with the block compiled")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    cfg = load_train_config()
    rows = {}
    runs = [("policy", v, False) for v in VARIANTS] + [("pretrain", "full", False)]
    if args.compile:
        runs += [("policy", v, True) for v in ("full", "goal")]
    for stage, variant, compiled in runs:
        model_cfg = ModelConfig.from_dict({**cfg.model.to_dict(), "variant": variant})
        policy = GoalPolicy(model_cfg, proprio_dim=PROPRIO, action_dim=ACTION, chunk=cfg.data.chunk,
                            privileged_dim=PRIVILEGED)
        name = variant + "+compile" if compiled else variant
        if compiled:
            policy.hyper.compile_blocks()
        objective = Objective(policy, cfg.losses, (torch.zeros(PRIVILEGED), torch.ones(PRIVILEGED)),
                              cfg.augment_pad_px)
        data = batch(stage, args.batch, cfg)
        if stage == "pretrain":
            data.pop("image_prev")
        started = time.perf_counter()
        t = time_steps(objective, stage, data, args.steps)
        rows[(stage, name)] = t
        if compiled:
            print(f"(compile and warm-up of {name}: {time.perf_counter() - started - t.sum():.0f} s)")
        print(f"{stage:8s} {name:15s} params {count_parameters(policy) / 1e6:5.2f} M  step median "
              f"{np.median(t) * 1e3:7.1f} ms  p99 {np.percentile(t, 99) * 1e3:7.1f} ms  "
              f"{args.batch / np.median(t):8.0f} samples/s", flush=True)
    ref = np.median(rows[("policy", "gcbc")])
    for stage, name in rows:
        if stage == "policy":
            print(f"policy stage, {name} vs gcbc: {np.median(rows[(stage, name)]) / ref:.2f}x the step time")


if __name__ == "__main__":
    main()
