"""Writes the tabletop's example goals and docs/tabletop_goals.png, one row per goal kind.

    python docs/make_tabletop_sheet.py [--seed 10000]

Example goals: ``examples/tabletop/<kind>/goal.png`` + ``goal.json`` (as ``hypergoal-sim goal`` writes them), for
the first d0 seed from ``--seed`` (evaluation seeds) that draws that kind. Contact sheet columns: that scene's first
frame, its goal image, then the goal images of the first d1 and d2 seeds of the kind; each tile names the goal.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from hypergoal.sim_bridge.cli import write_goal
from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.sim_bridge.tasks.tabletop import GOAL_KINDS, Tabletop, goal_summary

SCALE = 2
ROOT = Path(__file__).resolve().parent.parent


def kind_seed(kind: str, difficulty: str, first: int) -> int:
    """The first seed from ``first`` whose tabletop scene at ``difficulty`` draws a goal of ``kind``."""
    task = Tabletop()
    return next(s for s in range(first, first + 1000) if task.make_scene(difficulty, s).goal["kind"] == kind)


def tile(image: np.ndarray, label: str) -> np.ndarray:
    out = cv2.resize(image, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
    cv2.putText(out, label, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--out", type=Path, default=Path(__file__).with_name("tabletop_goals.png"))
    p.add_argument("--examples", type=Path, default=ROOT / "examples" / "tabletop")
    args = p.parse_args()
    rows = []
    with SimArm() as arm:
        for kind in GOAL_KINDS:
            seed = kind_seed(kind, "d0", args.seed)
            written = write_goal("tabletop", "d0", seed, args.examples / kind / "goal.png", force=True)
            ep = run_expert_episode(arm, "tabletop", "d0", seed)
            tiles = [tile(ep.images[0], f"d0 s{seed} start"), tile(ep.images[-1], f"d0 {goal_summary(written['goal'])}")]
            for difficulty in ("d1", "d2"):
                s = kind_seed(kind, difficulty, args.seed)
                ep = run_expert_episode(arm, "tabletop", difficulty, s)
                tiles.append(tile(ep.images[-1], f"{difficulty} {goal_summary(arm.scene.goal)}"))
            rows.append(np.concatenate(tiles, axis=1))
            print(f"{kind}: example seed {seed} -> {written['out']}", flush=True)
    cv2.imwrite(str(args.out), cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR),
                [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
