"""What --rerun costs the control loop: tick compute and tick lateness with and without the Rerun writer.

    python bench/bench_rerun.py [--robot zenoh|sim] [--bundle DIR] [--rate-hz 50] [--ticks 300] [--pairs 3]

The shipped pick_place bundle (default) drives the simulated arm on the scene of examples/pick_place/goal.json:
with ``--robot zenoh`` (default) `hypergoal-bridge --transport zenoh` in its own process, as a real arm would be,
with ``--robot sim`` the in-process arm in real time (its physics and rendering then run on the loop's thread).
Runs with and without a RerunLog sink alternate on one connection, so both see the same machine load. Per tick: compute (reading the arm, the policy and the
safety filter, the loop's own ``compute_ms``) and lateness (how late the tick started against its deadline).
Printed: median and p99 of each over all runs of a kind, missed ticks, ticks the writer dropped, and the ratio
with/without.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hypergoal.drivers.registry import open_arm
from hypergoal.runtime.goal import default_bundle, load_goal
from hypergoal.runtime.loop import ControlLoop, LoopConfig
from hypergoal.runtime.policy import Policy
from hypergoal.runtime.rerun_log import RerunLog
from hypergoal.sim_bridge.sim_driver import InProcessSimArm

ROOT = Path(__file__).resolve().parents[1]
GOAL = ROOT / "examples" / "pick_place" / "goal.png"


@contextlib.contextmanager
def simulated_arm(robot: str, scene: dict, rate_hz: float):
    """The arm the runs share: the bridge process over Zenoh, or the in-process arm."""
    if robot == "sim":
        with InProcessSimArm(scene["task"], scene["difficulty"], int(scene["seed"]), control_hz=rate_hz,
                             realtime=True) as arm:
            yield arm
        return
    bridge = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", "zenoh", "--task",
                               scene["task"], "--difficulty", scene["difficulty"], "--seed", str(scene["seed"]),
                               "--log-level", "WARNING"])
    try:
        with open_arm("zenoh") as arm:
            yield arm
    finally:
        bridge.send_signal(signal.SIGTERM)
        bridge.wait(20)


def one_run(arm, policy: Policy, goal, cfg: LoopConfig, rerun_path: Path | None) -> dict:
    started_ns, sinks = time.monotonic_ns(), []
    if rerun_path is not None:
        sinks.append(RerunLog(rerun_path, policy.image_shape, list(arm.robot.joint_names), cfg.epsilon,
                              started_ns=started_ns, goal_image=goal.image))
    result = ControlLoop(arm, policy, cfg, sinks=sinks, started_ns=started_ns).run()
    for sink in sinks:
        sink.close(result.summary())
    return {"compute_ms": result.compute_ms, "lateness_ms": result.lateness_ms, "missed": result.missed_ticks,
            "dropped": sinks[0].dropped if sinks else 0, "written": sinks[0].written if sinks else 0,
            "bytes": rerun_path.stat().st_size if rerun_path is not None else 0}


def stats(runs: list[dict]) -> dict:
    compute = np.concatenate([r["compute_ms"] for r in runs])
    late = np.concatenate([r["lateness_ms"] for r in runs])
    return {"compute_ms_median": float(np.median(compute)), "compute_ms_p99": float(np.percentile(compute, 99)),
            "lateness_ms_median": float(np.median(late)), "lateness_ms_p99": float(np.percentile(late, 99)),
            "missed_ticks": sum(r["missed"] for r in runs), "dropped_ticks": sum(r["dropped"] for r in runs),
            "ticks": int(compute.size), "rrd_bytes_per_tick": sum(r["bytes"] for r in runs) / max(1, compute.size)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", choices=("zenoh", "sim"), default="zenoh",
                   help="zenoh: the bridge in its own process (default); sim: the in-process arm")
    p.add_argument("--bundle", help="bundle folder (default: the one shipped for pick_place)")
    p.add_argument("--rate-hz", type=float, default=50.0, help="control rate (default 50)")
    p.add_argument("--ticks", type=int, default=300, help="ticks per run (default 300)")
    p.add_argument("--pairs", type=int, default=3, help="runs of each kind, alternated (default 3)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON document")
    args = p.parse_args()
    goal = load_goal(GOAL)
    policy = Policy.from_bundle(args.bundle or default_bundle(goal.scene["task"], None))
    policy.set_goal(goal.image)
    cfg = LoopConfig.load(policy, rate_hz=args.rate_hz, max_steps=args.ticks)
    cfg = LoopConfig(**{**cfg.__dict__, "epsilon": None})  # run every tick: no goal stop
    runs: dict[str, list[dict]] = {"without": [], "with": []}
    with tempfile.TemporaryDirectory() as tmp, simulated_arm(args.robot, goal.scene, cfg.rate_hz) as arm:
        for k in range(args.pairs):
            runs["without"].append(one_run(arm, policy, goal, cfg, None))
            runs["with"].append(one_run(arm, policy, goal, cfg, Path(tmp) / f"run{k}.rrd"))
    figures = {kind: stats(r) for kind, r in runs.items()}
    ratio = {key: figures["with"][key] / figures["without"][key] if figures["without"][key] else None
             for key in ("compute_ms_median", "compute_ms_p99", "lateness_ms_median", "lateness_ms_p99")}
    figures["ratio_with_over_without"] = ratio
    figures["setup"] = {"robot": args.robot, "bundle": str(policy.manifest.folder), "variant": policy.variant,
                        "rate_hz": cfg.rate_hz, "ticks_per_run": args.ticks, "pairs": args.pairs}
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"{policy.variant} bundle on --robot {args.robot}, {cfg.rate_hz:g} Hz, {args.pairs} x {args.ticks} ticks "
          f"of each kind, alternated")
    print("| loop tick | without --rerun | with --rerun | ratio |\n| --- | --- | --- | --- |")
    for key, name in (("compute_ms", "compute"), ("lateness_ms", "lateness")):
        for q in ("median", "p99"):
            a, b, r = figures["without"][f"{key}_{q}"], figures["with"][f"{key}_{q}"], ratio[f"{key}_{q}"]
            print(f"| {name} {q} [ms] | {a:.3f} | {b:.3f} | {'-' if r is None else f'{r:.2f}'} |")
    print(f"| missed ticks | {figures['without']['missed_ticks']} | {figures['with']['missed_ticks']} | |")
    print(f"| ticks dropped by the writer | - | {figures['with']['dropped_ticks']} | |")
    print(f"recording size: {figures['with']['rrd_bytes_per_tick'] / 1e3:.1f} kB per tick")


if __name__ == "__main__":
    main()
