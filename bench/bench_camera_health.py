"""Cost of hypergoal-run's camera health monitor (--camera-check) per tick, against the policy step it rides along.

    python bench/bench_camera_health.py [--bundle models/pick_place_gcbc] [--frames 40] [--repeats 20] [--out F.json]

Three things are timed in the same run, interleaved frame by frame, on one thread (onnxruntime one intra-op
thread): ``Policy.step`` of a shipped bundle (the baseline), the monitor on an ordinary tick (a new frame: the
sampled CRC-32 of the frozen check) and the monitor on a check tick (the first ticks and once a second: that hash
plus the frame statistics). Frames are the simulator's camera frames of the bundle's task (an arm moving through
random targets), 128x128 as the bundle takes them. Prints median and p99 [us] of each and their ratio to the
policy step's median.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from hypergoal.config import load_runtime_settings
from hypergoal.runtime.camera_health import CameraHealth
from hypergoal.runtime.goal import default_bundle
from hypergoal.runtime.policy import Policy
from hypergoal.sim_bridge.sim_arm import SimArm


def sim_frames(task: str, count: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """``count`` consecutive camera frames (count, H, W, 3) uint8 and joint positions (count, 7) [rad] of the arm
    moving towards random targets around home."""
    rng = np.random.default_rng(seed)
    images, joints = [], []
    with SimArm() as arm:
        obs = arm.reset(task, "d0", seed)
        target = arm.robot.home_rad.copy()
        for k in range(count):
            if k % 10 == 0:
                target = arm.robot.home_rad + rng.uniform(-0.3, 0.3, arm.robot.n_joints)
            images.append(obs.image)
            joints.append(obs.joint_pos_rad)
            arm.apply(target, 1.0)
            obs = arm.observe()
    return np.asarray(images), np.asarray(joints, np.float32)


def _stats(samples_ns: list[int]) -> dict:
    us = np.asarray(samples_ns) / 1e3
    return {"median_us": round(float(np.median(us)), 2), "p99_us": round(float(np.percentile(us, 99)), 2),
            "n": int(us.size)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", default=None, help="bundle folder (default: the pick_place default of models/)")
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--out", default=None, help="also write the results as JSON here")
    args = p.parse_args()
    bundle = Path(args.bundle) if args.bundle else default_bundle("pick_place")
    policy = Policy.from_bundle(bundle, threads=1)
    task = policy.manifest.doc.training.tasks[0]
    images, joints = sim_frames(task, args.frames)
    policy.set_goal(images[-1])
    settings = load_runtime_settings().camera_check
    rate = policy.manifest.control_hz
    ordinary = CameraHealth(policy.manifest.doc.camera, "warn", rate, settings, policy.image_shape)
    checking = CameraHealth(policy.manifest.doc.camera, "warn", rate, settings, policy.image_shape)
    checking.period_ticks = 1  # every call a check tick
    big = 1 << 40  # steps far past the first ticks; ordinary's next check never comes
    ordinary._next_check = big + 10 * args.frames * args.repeats
    timings: dict[str, list[int]] = {"policy_step": [], "monitor_tick": [], "monitor_check_tick": []}
    for f in range(3):  # warm-up
        policy.step(images[f], joints[f], 1.0)
    stamp = 0
    for r in range(args.repeats):
        for f in range(len(images)):
            stamp += 1
            t0 = time.perf_counter_ns()
            policy.step(images[f], joints[f], 1.0)
            t1 = time.perf_counter_ns()
            ordinary.observe(big + stamp, images[f], stamp)
            t2 = time.perf_counter_ns()
            checking.observe(big + stamp, images[f], stamp)
            t3 = time.perf_counter_ns()
            timings["policy_step"].append(t1 - t0)
            timings["monitor_tick"].append(t2 - t1)
            timings["monitor_check_tick"].append(t3 - t2)
    result = {name: _stats(v) for name, v in timings.items()}
    base = result["policy_step"]["median_us"]
    for name in ("monitor_tick", "monitor_check_tick"):
        result[name]["ratio_to_policy_step_median"] = round(result[name]["median_us"] / base, 4)
        result[name]["p99_ratio_to_policy_step_median"] = round(result[name]["p99_us"] / base, 4)
    assert not any(ordinary.counts.values()) and not any(checking.counts.values()), "a clean frame raised an alarm"
    result["setup"] = {"bundle": str(bundle), "variant": policy.variant, "frames": len(images),
                       "repeats": args.repeats, "image_shape": list(policy.image_shape), "threads": 1}
    for name in ("policy_step", "monitor_tick", "monitor_check_tick"):
        r = result[name]
        ratio = "" if name == "policy_step" else f", {r['ratio_to_policy_step_median']:.2%} of a policy step"
        print(f"{name:20s} median {r['median_us']:9.1f} us  p99 {r['p99_us']:9.1f} us{ratio}")
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
