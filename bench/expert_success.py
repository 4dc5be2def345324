"""Scripted-expert success rate per task x difficulty, with and without DART noise (a markdown table).

    python bench/expert_success.py [--seed 5000] [--episodes 50] [--noise 0.03] [--workers 2] [--randomize LEVEL]

Runs without rendering (``record_images=False``): the physics, and so success, is the same as with images
(tests/test_sim.py checks it bit for bit). Seeds start at 5000 by default, away from the seeds tuned on.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time

import numpy as np

from hypergoal.sim_bridge.tasks import DIFFICULTIES, TASKS

_ARM = None


def _init(randomize: str | None = None) -> None:
    global _ARM
    from hypergoal.sim_bridge.sim_arm import SimArm

    _ARM = SimArm(randomize=randomize)


def _run(job: tuple[str, str, int, float]) -> tuple[tuple[str, str, int, float], bool]:
    from hypergoal.sim_bridge.episode import run_expert_episode

    return job, run_expert_episode(_ARM, *job, record_images=False).succeeded


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=5000)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--noise", type=float, default=0.03)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--tasks", default=",".join(TASKS))
    p.add_argument("--difficulties", default=",".join(DIFFICULTIES))
    p.add_argument("--randomize", default=None, metavar="LEVEL", help="scene randomisation (config/randomize.yaml)")
    args = p.parse_args()
    tasks, difficulties = args.tasks.split(","), args.difficulties.split(",")
    noises = (0.0, args.noise)
    jobs = [(t, d, s, n) for t in tasks for d in difficulties for n in noises
            for s in range(args.seed, args.seed + args.episodes)]
    results: dict[tuple[str, str, float], list[tuple[int, bool]]] = {}
    start = time.monotonic()
    with mp.get_context("spawn").Pool(args.workers, initializer=_init, initargs=(args.randomize,)) as pool:
        for (t, d, s, n), ok in pool.imap(_run, jobs, chunksize=4):
            results.setdefault((t, d, n), []).append((s, ok))
    header = " | ".join(f"{d} σ={n:g}" for d in difficulties for n in noises)
    print(f"| task | {header} |")
    print("|---" * (1 + len(difficulties) * len(noises)) + "|")
    for t in tasks:
        cells = [f"{np.mean([ok for _, ok in results[(t, d, n)]]):.2f}" for d in difficulties for n in noises]
        print(f"| {t} | " + " | ".join(cells) + " |")
    failures = {k: [s for s, ok in v if not ok] for k, v in results.items() if not all(ok for _, ok in v)}
    print(f"\n{len(jobs)} episodes, randomize {args.randomize or 'off'}, seeds {args.seed}-{args.seed + args.episodes - 1}, "
          f"{time.monotonic() - start:.0f} s; failed seeds: {failures or 'none'}")


if __name__ == "__main__":
    main()
