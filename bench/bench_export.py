"""Export benchmark: export time, bundle size, fp32 vs int8 vs fp16 per-step latency and action error, in one run.

    python bench/bench_export.py [--checkpoint models/pick_place_d0_full.pt] [--dynamo]

The int8 bundle quantises the hypernetwork's weights (dynamic quantisation), the fp16 bundle stores them as
float16 (computed in float32); latency is one Policy.step (encode, theta, target MLP) at batch 1 on one thread, the
bundles interleaved so machine noise hits them alike.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from hypergoal.export.bundle import export_bundle
from hypergoal.runtime.policy import Policy

ROOT = Path(__file__).resolve().parents[1]
#: the goal threshold the timed bundles carry (a checkpoint without its demos carries none; timing does not use it)
TIMING_EPSILON = 1.5


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default=str(ROOT / "models/pick_place_d0_full.pt"))
    p.add_argument("--dynamo", action="store_true", help="also time torch's torch.export-based exporter")
    p.add_argument("--steps", type=int, default=400)
    args = p.parse_args()
    rows, policies = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        kinds = [("fp32", {}), ("int8", {"int8": True}), ("fp16", {"fp16": True})]
        kinds += [("fp32 dynamo", {"dynamo": True})] if args.dynamo else []
        for name, kw in kinds:
            start = time.monotonic()
            result = export_bundle(args.checkpoint, Path(tmp) / name.replace(" ", "_"), log=lambda *_: None, epsilon=TIMING_EPSILON, **kw)
            parity = result.parity[next((k for k in ("int8", "fp16") if kw.get(k)), "fp32")]
            rows[name] = {"export_s": time.monotonic() - start, "bundle_mb": sum(result.files.values()) / 1e6,
                          "joint_err_max_rad": parity["joint_max_abs_rad"],
                          "joint_err_median_rad": parity["joint_median_abs_rad"],
                          "action_err_max_norm": parity["action_norm_max_abs"]}
            policies[name] = Policy.from_bundle(result.out)
        rng = np.random.default_rng(0)
        frames = rng.integers(0, 256, (16, 128, 128, 3), dtype=np.uint8)
        for policy in policies.values():
            policy.set_goal(frames[0])
        times = {name: [] for name in policies}
        for k in range(args.steps):
            for name, policy in policies.items():
                t = time.perf_counter()
                policy.step(frames[k % 16], np.zeros(7, np.float32), 1.0)
                times[name].append(time.perf_counter() - t)
        base = np.median(times["fp32"][20:])
        print(f"{'bundle':12} {'export':>8} {'size':>8} {'step median':>12} {'p99':>8} {'vs fp32':>8} "
              f"{'joint err max':>14} {'median':>10}")
        for name, row in rows.items():
            ms = np.array(times[name][20:]) * 1e3
            row.update(step_median_ms=float(np.median(ms)), step_p99_ms=float(np.percentile(ms, 99)),
                       step_vs_fp32=float(np.median(ms) / (base * 1e3)))
            print(f"{name:12} {row['export_s']:6.1f} s {row['bundle_mb']:5.1f} MB {row['step_median_ms']:9.3f} ms "
                  f"{row['step_p99_ms']:6.2f} ms {row['step_vs_fp32']:7.2f}x {row['joint_err_max_rad']:11.2e} rad "
                  f"{row['joint_err_median_rad']:.1e}")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
