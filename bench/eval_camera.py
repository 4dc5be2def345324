"""hypergoal-eval --perturb camera with only some of the camera degradations, to tell which one hurts.

    python bench/eval_camera.py --pixel-noise-std 4 -- \\
        --bundle models/pick_place_gcbc --task pick_place --difficulty d0 --episodes 30 --out runs/diag/r.json

The degradations given here take the place of evaluation/evaluate.py's CAMERA_PERTURBATION; those not given are
off. Everything after "--" goes to hypergoal-eval unchanged, with --perturb camera added.
"""

from __future__ import annotations

import argparse
import sys

import hypergoal.evaluation.evaluate as evaluate


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pixel-noise-std", type=float, default=0.0, help="Gaussian pixel noise [0-255 units]")
    p.add_argument("--brightness", type=float, default=0.0, help="per-episode image gain drawn from 1 +- this")
    p.add_argument("--pose-jitter-m", type=float, default=0.0, help="per-episode camera offset per axis [m] (+-)")
    p.add_argument("--pose-jitter-rad", type=float, default=0.0, help="per-episode camera rotation [rad] (+-)")
    args, rest = p.parse_known_args()
    camera = {"pixel_noise_std": args.pixel_noise_std, "brightness": args.brightness,
              "pose_jitter_m": args.pose_jitter_m, "pose_jitter_rad": args.pose_jitter_rad}
    return evaluate.main([a for a in rest if a != "--"] + ["--perturb", "camera"], camera_perturbation=camera)


if __name__ == "__main__":
    sys.exit(main())
