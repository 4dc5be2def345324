"""Two models' closed-loop success compared on the same seeds, with their uncertainty (evaluation/compare.py).

    python bench/compare_models.py --pair pick_place fullsharp gcbcsharp --pair stack fullsharp gcbcsharp \\
        [--root docs/results] [--difficulty d0 d1 d2]

Reads <root>/<task>_<model>_<d>.json (hypergoal-eval reports, as bench/results_table.py names them). Prints one
markdown row per pair and difficulty, and one pooled over the difficulties: each model's success rate with its
Wilson 95 % interval, the rollouts only A or only B solved, and McNemar's exact two-sided p-value -- below 0.05, a
difference this lopsided would be rare between equally good models.
"""

from __future__ import annotations

import argparse
import json
import sys
from functools import reduce
from pathlib import Path

from hypergoal.evaluation.compare import pair_reports, wilson_interval


def _rate(successes: int, n: int) -> str:
    low, high = wilson_interval(successes, n)
    return f"{successes / n:.2f} ({low:.2f}-{high:.2f})"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pair", nargs=3, action="append", required=True, metavar=("TASK", "A", "B"))
    p.add_argument("--root", type=Path, default=Path("docs/results"))
    p.add_argument("--difficulty", nargs="+", default=["d0", "d1", "d2"])
    args = p.parse_args()
    print("| task | A | B | difficulty | A success (95 % CI) | B success (95 % CI) | only A | only B | p (McNemar) |")
    print("| --- " * 9 + "|")
    for task, a, b in args.pair:
        pairs = []
        for d in args.difficulty:
            paths = [args.root / f"{task}_{m}_{d}.json" for m in (a, b)]
            missing = [str(x) for x in paths if not x.exists()]
            if missing:
                print(f"compare_models: no report {', '.join(missing)}; run hypergoal-eval for it first.",
                      file=sys.stderr)
                return 1
            pairs.append((d, pair_reports(*(json.loads(x.read_text()) for x in paths))))
        pooled = reduce(lambda x, y: x + y, (q for _, q in pairs))
        for d, q in [*pairs, ("pooled", pooled)]:
            print(f"| {task} | {a} | {b} | {d} | {_rate(q.solved_a, q.n)} | {_rate(q.solved_b, q.n)} | "
                  f"{q.only_a} | {q.only_b} | {q.p_value:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
