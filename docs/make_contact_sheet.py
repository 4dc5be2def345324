"""Writes docs/goal_contact_sheet.png: one goal image (the expert's final frame) per task x difficulty.

    python docs/make_contact_sheet.py [--seed 0]

Rows are tasks, columns d0, d1, d2; each tile is labelled with the seed and the target candidate.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.sim_bridge.tasks import DIFFICULTIES, TASKS

SCALE = 2


def goal_tile(arm: SimArm, task: str, difficulty: str, seed: int) -> np.ndarray:
    for s in range(seed, seed + 10):  # the first seed whose expert finishes
        ep = run_expert_episode(arm, task, difficulty, s)
        if ep.succeeded:
            break
    tile = cv2.resize(ep.images[-1], None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
    label = f"{task} {difficulty} s{s} t{ep.target}"
    cv2.putText(tile, label, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
    return tile


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path(__file__).with_name("goal_contact_sheet.png"))
    args = p.parse_args()
    with SimArm() as arm:
        rows = [np.concatenate([goal_tile(arm, t, d, args.seed) for d in DIFFICULTIES], axis=1) for t in TASKS]
    cv2.imwrite(str(args.out), cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
