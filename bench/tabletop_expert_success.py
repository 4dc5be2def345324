"""Scripted-expert success on the tabletop per goal kind x difficulty, with and without DART noise (markdown).

    python bench/tabletop_expert_success.py [--seed 5000] [--episodes 40] [--noises 0,0.03] [--workers 2]

Measured as bench/expert_success.py measures the single tasks: no rendering (the physics, and so success, is the
same as with images), seeds from 5000 (away from the seeds tuned on). Each goal kind's cell holds the first
``--episodes`` seeds from ``--seed`` whose scene draws that kind at that difficulty. Each episode's result goes to
stderr as it comes in.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time

import numpy as np

from hypergoal.sim_bridge.tasks import DIFFICULTIES
from hypergoal.sim_bridge.tasks.tabletop import GOAL_KINDS, GOALS, Tabletop, goal_summary

_ARM = None


def _init() -> None:
    global _ARM
    from hypergoal.sim_bridge.sim_arm import SimArm

    _ARM = SimArm()


def _run(job: tuple[str, int, float]) -> tuple[tuple[str, int, float], bool, int]:
    from hypergoal.sim_bridge.episode import run_expert_episode

    ep = run_expert_episode(_ARM, "tabletop", *job, record_images=False)
    return job, ep.succeeded, ep.target


def seeds_per_kind(difficulty: str, first: int, episodes: int) -> dict[str, list[int]]:
    """Goal kind -> the first ``episodes`` seeds from ``first`` whose scene at ``difficulty`` draws it."""
    task = Tabletop()
    out: dict[str, list[int]] = {k: [] for k in GOAL_KINDS}
    seed = first
    while any(len(v) < episodes for v in out.values()):
        kind = GOALS[task.make_scene(difficulty, seed).target]["kind"]
        if len(out[kind]) < episodes:
            out[kind].append(seed)
        seed += 1
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=5000)
    p.add_argument("--episodes", type=int, default=40, help="episodes per goal kind and cell")
    p.add_argument("--noises", default="0,0.03", help="DART sigmas [rad], comma-separated (default 0,0.03)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--difficulties", default=",".join(DIFFICULTIES))
    args = p.parse_args()
    difficulties = args.difficulties.split(",")
    noises = tuple(float(n) for n in args.noises.split(","))
    per_cell = [[(d, s, n) for s in seeds] for d in difficulties for n in noises
                for seeds in seeds_per_kind(d, args.seed, args.episodes).values()]
    # round-robin over the cells, so an interrupted run has filled every cell about as far
    jobs = [cell[i] for i in range(args.episodes) for cell in per_cell]
    results: dict[tuple[str, str, float], list[bool]] = {}
    failures: list[str] = []
    start = time.monotonic()
    with mp.get_context("spawn").Pool(args.workers, initializer=_init) as pool:
        for (d, s, n), ok, target in pool.imap_unordered(_run, jobs, chunksize=2):
            results.setdefault((GOALS[target]["kind"], d, n), []).append(ok)
            print(f"{d} σ={n:g} seed {s} {goal_summary(GOALS[target])}: {'ok' if ok else 'FAILED'}", file=sys.stderr,
                  flush=True)
            if not ok:
                failures.append(f"{d} σ={n:g} seed {s} ({goal_summary(GOALS[target])})")
    header = " | ".join(f"{d} σ={n:g}" for d in difficulties for n in noises)
    print(f"| goal kind | {header} |")
    print("|---" * (1 + len(difficulties) * len(noises)) + "|")
    for kind in GOAL_KINDS:
        cells = [f"{np.mean(results[(kind, d, n)]):.2f}" for d in difficulties for n in noises]
        print(f"| {kind} | " + " | ".join(cells) + " |")
    pooled = [f"{np.mean([ok for k in GOAL_KINDS for ok in results[(k, d, n)]]):.2f}"
              for d in difficulties for n in noises]
    print("| pooled | " + " | ".join(pooled) + " |")
    print(f"\n{len(jobs)} episodes, {args.episodes} per goal kind and cell, seeds from {args.seed}, "
          f"{time.monotonic() - start:.0f} s; failed: {'; '.join(sorted(failures)) or 'none'}")


if __name__ == "__main__":
    main()
