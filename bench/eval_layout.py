"""hypergoal-eval with one difficulty's scene randomisation changed, to tell what makes a level hard.

    python bench/eval_layout.py --position-jitter-m 0.05 --yaw-jitter-rad 0 -- \\
        --bundle runs/bundles/pick_place_full --task pick_place --difficulty d1 --episodes 30 --out runs/diag/r.json

The named --difficulty keeps its mirror_layout and min_separation_m; only the jitter ranges given here replace
config/tasks.yaml's (in this process only). Everything after "--" goes to hypergoal-eval unchanged.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import hypergoal.sim_bridge.tasks.base as task_base
from hypergoal.evaluation.evaluate import main as evaluate_main


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--position-jitter-m", type=float, help="x/y jitter of every object [m] (+-)")
    p.add_argument("--yaw-jitter-rad", type=float, help="yaw jitter of every object [rad] (+-)")
    args, rest = p.parse_known_args()
    changes = {k: v for k, v in (("position_jitter_m", args.position_jitter_m),
                                 ("yaw_jitter_rad", args.yaw_jitter_rad)) if v is not None}
    configured = task_base.load_difficulty
    task_base.load_difficulty = lambda name: dataclasses.replace(configured(name), **changes)
    return evaluate_main([a for a in rest if a != "--"])


if __name__ == "__main__":
    sys.exit(main())
