"""Scripted-expert success on the tabletop per goal kind x difficulty, with and without DART noise (markdown).

    python bench/tabletop_expert_success.py [--seed 5000] [--episodes 40] [--noises 0,0.03] [--workers 2]
                                            [--out docs/results/tabletop_expert/report.json]

Measured as bench/expert_success.py measures the single tasks: no rendering (the physics, and so success, is the
same as with images). Each goal kind's cell holds the first ``--episodes`` seeds from ``--seed`` whose scene draws
that kind at that difficulty. The table gives successes/episodes and the Wilson 95 % interval of each cell; each
episode's result goes to stderr as it comes in; ``--out`` also writes every cell and episode as JSON.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

from hypergoal.evaluation.compare import wilson_interval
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


def cell_text(oks: list[bool]) -> str:
    """``38/40 (0.83-0.99)``: successes/episodes and the Wilson 95 % interval."""
    low, high = wilson_interval(sum(oks), len(oks))
    return f"{sum(oks)}/{len(oks)} ({low:.2f}-{high:.2f})"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=5000)
    p.add_argument("--episodes", type=int, default=40, help="episodes per goal kind and cell")
    p.add_argument("--noises", default="0,0.03", help="DART sigmas [rad], comma-separated (default 0,0.03)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--difficulties", default=",".join(DIFFICULTIES))
    p.add_argument("--out", default=None, help="also write the cells and episodes as JSON here")
    args = p.parse_args()
    difficulties = args.difficulties.split(",")
    noises = tuple(float(n) for n in args.noises.split(","))
    per_cell = [[(d, s, n) for s in seeds] for d in difficulties for n in noises
                for seeds in seeds_per_kind(d, args.seed, args.episodes).values()]
    # round-robin over the cells, so an interrupted run has filled every cell about as far
    jobs = [cell[i] for i in range(args.episodes) for cell in per_cell]
    results: dict[tuple[str, str, float], list[bool]] = {}
    episodes: list[dict] = []
    start = time.monotonic()
    with mp.get_context("spawn").Pool(args.workers, initializer=_init) as pool:
        for (d, s, n), ok, target in pool.imap_unordered(_run, jobs, chunksize=2):
            results.setdefault((GOALS[target]["kind"], d, n), []).append(ok)
            episodes.append({"difficulty": d, "noise_rad": n, "seed": s, "goal": GOALS[target], "success": ok})
            print(f"{d} σ={n:g} seed {s} {goal_summary(GOALS[target])}: {'ok' if ok else 'FAILED'}", file=sys.stderr,
                  flush=True)
    seconds = time.monotonic() - start
    cells = [(d, n) for d in difficulties for n in noises]
    print("| goal kind | " + " | ".join(f"{d} σ={n:g}" for d, n in cells) + " |")
    print("|---" * (1 + len(cells)) + "|")
    for kind in GOAL_KINDS:
        print(f"| {kind} | " + " | ".join(cell_text(results[(kind, d, n)]) for d, n in cells) + " |")
    pooled = {(d, n): [ok for k in GOAL_KINDS for ok in results[(k, d, n)]] for d, n in cells}
    print("| pooled | " + " | ".join(cell_text(pooled[c]) for c in cells) + " |")
    failures = sorted(f"{e['difficulty']} σ={e['noise_rad']:g} seed {e['seed']} ({goal_summary(e['goal'])})"
                      for e in episodes if not e["success"])
    print(f"\n{len(jobs)} episodes, {args.episodes} per goal kind and cell, seeds from {args.seed}, {seconds:.0f} s; "
          f"failed: {'; '.join(failures) or 'none'}")
    if args.out:
        report = {"command": "python bench/tabletop_expert_success.py " + " ".join(sys.argv[1:]),
                  "first_seed": args.seed, "episodes_per_cell": args.episodes, "seconds": round(seconds),
                  "cells": [{"goal_kind": k, "difficulty": d, "noise_rad": n, "successes": sum(results[(k, d, n)]),
                             "episodes": len(results[(k, d, n)]),
                             "success_ci95": list(wilson_interval(sum(results[(k, d, n)]), len(results[(k, d, n)])))}
                            for k in GOAL_KINDS for d, n in cells],
                  "episodes": sorted(episodes, key=lambda e: (e["difficulty"], e["noise_rad"], e["seed"]))}
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
