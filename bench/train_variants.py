"""Train every variant at the same budget on one pretrained encoder and compare validation action MSE.

    python bench/train_variants.py --data data/pick_place_d0.hdf5 --encoder-from runs/pp_d0_full/model.pt \
        --epochs 15 --out runs/variants

Each variant gets the same cached latents, policy-stage epochs, batch size and learning-rate schedule; the table
lists validation action MSE (normalised units), first-action joint RMSE [rad], parameters and training time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.training.config import TrainConfig
from hypergoal.training.models.config import VARIANTS
from hypergoal.training.models.policy import count_parameters
from hypergoal.training.trainer import build_policy


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True)
    p.add_argument("--encoder-from", required=True)
    p.add_argument("--epochs", type=int, default=15)
    p.add_argument("--out", type=Path, default=Path("runs/variants"))
    p.add_argument("--variants", default=",".join(VARIANTS))
    args = p.parse_args()
    rows = []
    for variant in args.variants.split(","):
        out = args.out / variant / "model.pt"
        cmd = [sys.executable, "-m", "hypergoal.training.cli", "--data", *args.data, "--out", str(out),
               "--variant", variant, "--epochs", str(args.epochs), "--encoder-from", args.encoder_from, "--force",
               "--json"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            sys.exit(f"{variant} failed: {proc.stderr.strip()}")
        summary = json.loads(proc.stdout.strip().splitlines()[-1])
        ckpt = load_checkpoint(out)
        params = count_parameters(build_policy(TrainConfig.from_dict(ckpt["config"]), ckpt["dims"]))
        rows.append((variant, summary["valid"]["policy"], summary["valid"]["joint_rmse_rad"], params,
                     summary["seconds"], summary["samples_per_s"].get("policy", 0.0)))
        print(f"{variant}: done in {summary['seconds']:.0f} s", flush=True)
    print("\n| variant | valid action MSE (normalised) | first-action joint RMSE [rad] | parameters | policy-stage "
          "time [s] | samples/s |")
    print("|---|---|---|---|---|---|")
    for variant, mse, rmse, params, seconds, speed in rows:
        print(f"| {variant} | {mse:.4f} | {rmse:.4f} | {params / 1e6:.2f} M | {seconds:.0f} | {speed:.0f} |")


if __name__ == "__main__":
    main()
