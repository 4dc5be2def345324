"""Goal threshold epsilon chosen in closed loop: what each epsilon would have said, from rollouts run to the end.

    python bench/epsilon_closed_loop.py --bundle models/pick_place_gcbc --task pick_place --difficulty d0 d1 d2 \\
        --episodes 30 --seed 20000 --out docs/diagnostics/pick_place_epsilon.json

hypergoal-export calibrates epsilon on held-out demos, where every "goal" frame is the demo's own final frame: the
cube exactly where the goal image shows it. A policy sets the cube down a centimetre or two away, still on the plate
(the task done), and its latent distance can stay above that epsilon with the arm home: an undetected success.

Here each rollout runs with goal detection off to the episode limit (the same Policy and control loop as
hypergoal-eval), recording the latent distance and the simulator's success signal after every tick. The runs are
lockstep and deterministic, so for any epsilon the tick at which the loop's detection would have stopped the run
(``goal_stop_tick``) and the success signal at that tick are exactly what a run with that epsilon gives. Printed
per epsilon: success rate, detection accuracy, recall and precision, pooled over the difficulties; the chosen one
maximises accuracy (middle of a tied range). Use seeds clear of training (0-2199) and of the evaluation (10000+),
then apply it with ``hypergoal-export CKPT --epsilon E`` and evaluate on the evaluation seeds.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hypergoal.evaluation.evaluate import detection_rates, evaluate, goal_stop_tick
from hypergoal.runtime.loop import GoalCheck
from hypergoal.runtime.policy import Policy

#: candidate thresholds, as multiples of the bundle's epsilon
GRID = np.round(np.arange(0.5, 3.0001, 0.05), 2)


def outcomes(traces: list[tuple[np.ndarray, np.ndarray]], epsilon: float, hold_ticks: int) -> dict:
    """Detection figures over rollouts ``traces`` [(distances (T,), success after each tick (T,) bool)] had
    the loop used ``epsilon``."""
    env, auto = [], []
    for distances, success in traces:
        tick = goal_stop_tick(distances, epsilon, hold_ticks)
        auto.append(tick is not None)
        env.append(bool(success[-1] if tick is None else success[tick]))
    return {"epsilon": float(epsilon), **detection_rates(env, auto)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", required=True)
    p.add_argument("--task", required=True)
    p.add_argument("--difficulty", nargs="+", default=["d0", "d1", "d2"])
    p.add_argument("--episodes", type=int, default=30, help="rollouts per difficulty")
    p.add_argument("--seed", type=int, default=20000)
    p.add_argument("--out", type=Path)
    args = p.parse_args()
    policy = Policy.from_bundle(args.bundle, threads=1)
    bundle_goal = GoalCheck.of(policy.manifest)  # the threshold hypergoal-export calibrated, and its hold ticks
    epsilon, hold = bundle_goal.epsilon, bundle_goal.hold_ticks
    traces, per_difficulty = [], {}
    for d in args.difficulty:
        seeds = list(range(args.seed, args.seed + args.episodes))
        rollouts = evaluate(policy, args.task, d, seeds, detection=False, trace_success=True)
        for r in rollouts:
            assert len(r.distances) == len(r.success_trace), "a tick without a policy step (stale observation)"
        per_difficulty[d] = [(r.distances, r.success_trace) for r in rollouts]
        traces += per_difficulty[d]
    rows = [outcomes(traces, m * epsilon, hold) for m in GRID]
    accuracy = np.array([r["detection_accuracy"] for r in rows])
    tied = np.flatnonzero(accuracy >= accuracy.max() - 1e-12)
    best = outcomes(traces, float(epsilon * (GRID[tied[0]] + GRID[tied[-1]]) / 2), hold)
    current = outcomes(traces, epsilon, hold)
    print(f"{len(traces)} rollouts of {args.task} {' '.join(args.difficulty)} to tick {len(traces[0][0])}, "
          f"seeds {args.seed}+ (hold {hold} ticks)")
    print("epsilon  success  auto   accuracy  recall  precision")
    for r in rows[::5] + [current, best]:
        tag = "  (bundle)" if r is current else "  (chosen)" if r is best else ""
        print(f"{r['epsilon']:7.3f}  {r['success_rate']:.2f}     {r['auto_success_rate']:.2f}   "
              f"{r['detection_accuracy']:.2f}      {r['detection_recall'] or 0:.2f}    "
              f"{r['detection_precision'] or 0:.2f}{tag}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({
            "bundle": args.bundle, "task": args.task, "difficulties": args.difficulty, "episodes": args.episodes,
            "first_seed": args.seed, "hold_ticks": hold, "bundle_epsilon": current, "chosen": best,
            "per_difficulty_at_chosen": {d: outcomes(t, best["epsilon"], hold) for d, t in per_difficulty.items()},
            "grid": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
