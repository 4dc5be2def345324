"""Grasp attempts per closed-loop rollout: does a policy retry after closing on nothing?

    python bench/grasp_attempts.py --bundle runs/bundles/pick_place_gcbc2200e48 --bundle models/pick_place_gcbc \\
        --task pick_place --difficulty d2 --episodes 10 --seed 10000 [--out docs/diagnostics/x.json]

For each seed: the expert's goal image (hypergoal-sim goal), then hypergoal-run --fast --record with each bundle;
an attempt is the recorded gripper command falling below 0.2 after being above 0.8 (hysteresis, so chatter around
one value is not counted). Prints per bundle the successes, the rollouts with more than one attempt and the
attempts per rollout.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from hypergoal.runtime.recorder import read_steps

CLOSED_BELOW, OPEN_ABOVE = 0.2, 0.8


def attempts(gripper_cmd) -> int:
    count, is_open = 0, True
    for c in gripper_cmd:
        if is_open and c < CLOSED_BELOW:
            count, is_open = count + 1, False
        elif not is_open and c > OPEN_ABOVE:
            is_open = True
    return count


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", action="append", required=True)
    p.add_argument("--task", default="pick_place")
    p.add_argument("--difficulty", default="d2")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--max-steps", type=int, default=400)
    p.add_argument("--out", type=Path)
    args = p.parse_args()
    results = {b: [] for b in args.bundle}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seed, args.seed + args.episodes):
            goal = Path(tmp) / str(seed) / "goal.png"
            subprocess.run([sys.executable, "-m", "hypergoal.sim_bridge.cli", "goal", "--task", args.task,
                            "--difficulty", args.difficulty, "--seed", str(seed), "--out", str(goal)],
                           check=True, capture_output=True)
            for k, bundle in enumerate(args.bundle):
                record = Path(tmp) / str(seed) / f"run{k}"
                proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal),
                                       "--bundle", bundle, "--fast", "--json", "--max-steps", str(args.max_steps),
                                       "--record", str(record)], capture_output=True, text=True)
                summary = json.loads(proc.stdout.strip().splitlines()[-1])
                results[bundle].append({"seed": seed, "env_success": summary["env_success"],
                                        "attempts": attempts(read_steps(record)["gripper_cmd"]),
                                        "steps": summary["steps"]})
    for bundle, rows in results.items():
        print(f"{bundle}: success {sum(r['env_success'] for r in rows)}/{len(rows)}, more than one attempt in "
              f"{sum(r['attempts'] > 1 for r in rows)}, attempts per rollout {[r['attempts'] for r in rows]}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"task": args.task, "difficulty": args.difficulty, "results": results},
                                       indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
