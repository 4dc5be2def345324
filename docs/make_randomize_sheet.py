"""Writes docs/randomize_contact_sheet.png: one task's first frame under 8 scene randomisations, beside the scene
as compiled.

    python docs/make_randomize_sheet.py [--task pick_place] [--difficulty d0] [--level standard] [--seed 0]

Each row starts with the scene of ``seed`` as compiled (no --randomize), then seeds seed .. seed + 3 at a level,
each labelled with its seed and the table texture drawn. Upper row: the level asked; lower row: the same seeds at
``strong``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.sim_bridge.tasks import DIFFICULTIES, TASKS

SCALE = 1
TILES = 4  # randomised tiles a row


def _label(image: np.ndarray, text: str) -> np.ndarray:
    tile = cv2.resize(image, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
    cv2.putText(tile, text, (3, tile.shape[0] - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.32, (255, 255, 255), 1, cv2.LINE_AA)
    return tile


def row(task: str, difficulty: str, level: str, seed: int) -> np.ndarray:
    """(H, (TILES + 1) W, 3): the compiled scene of ``seed``, then seeds seed .. seed + TILES - 1 at ``level``."""
    with SimArm() as arm:
        tiles = [_label(arm.reset(task, difficulty, seed).image, f"s{seed} compiled")]
    with SimArm(randomize=level) as arm:
        for s in range(seed, seed + TILES):
            image = arm.reset(task, difficulty, s).image
            tiles.append(_label(image, f"{level[:3]} s{s} {arm.scene_draw.table_texture}"))
    return np.concatenate(tiles, axis=1)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="pick_place", choices=list(TASKS))
    p.add_argument("--difficulty", default="d0", choices=list(DIFFICULTIES))
    p.add_argument("--level", default="standard")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path(__file__).with_name("randomize_contact_sheet.png"))
    args = p.parse_args()
    sheet = np.concatenate([row(args.task, args.difficulty, level, args.seed) for level in (args.level, "strong")])
    cv2.imwrite(str(args.out), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"wrote {args.out} ({args.out.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
