"""The results table (like the method's Table 1) from hypergoal-eval reports: runs/eval/<task>_<variant>_<d>/report.json.

    python bench/results_table.py [--root runs/eval]

One row per (task, variant): success rate per difficulty, then auto-success, detection accuracy and recall pooled
over the difficulties, and the per-step compute median.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

ORDER = ["fullk8", "gcbck8", "full", "goal", "hyperzero", "gcbc", "noshaping"]
NAMES = {"fullk8": "Hyper-GoalNet (full), chunk 8", "gcbck8": "GCBC, chunk 8", "full": "Hyper-GoalNet (full)", "goal": "Hyper-GoalNet G", "hyperzero": "HyperZero", "gcbc": "GCBC",
         "noshaping": "full without latent shaping"}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", default="runs/eval")
    args = p.parse_args()
    cells = defaultdict(dict)
    for path in sorted(Path(args.root).glob("*/report.json")):
        r = json.loads(path.read_text())
        variant = path.parent.name[len(r["task"]) + 1:].rsplit("_", 1)[0]
        cells[(r["task"], variant)][r["difficulty"]] = r
    print("| task | model | d0 | d1 | d2 | auto success | detection acc. | detection recall | step ms |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for (task, variant), by_d in sorted(cells.items(), key=lambda kv: (kv[0][0], ORDER.index(kv[0][1])
                                                                       if kv[0][1] in ORDER else 99)):
        rates = [f"{by_d[d]['success_rate']:.2f}" if d in by_d else "–" for d in ("d0", "d1", "d2")]
        reps = list(by_d.values())
        n = sum(r["episodes"] for r in reps)
        pooled = lambda key: sum(r[key] * r["episodes"] for r in reps) / n  # noqa: E731
        env_ok = sum(r["success_rate"] * r["episodes"] for r in reps)
        recall = (sum((r["detection_recall"] or 0) * r["success_rate"] * r["episodes"] for r in reps) / env_ok
                  if env_ok else None)
        step = sorted(r["step_ms_median"] for r in reps)[len(reps) // 2]
        print(f"| {task} | {NAMES.get(variant, variant)} | {' | '.join(rates)} | {pooled('auto_success_rate'):.2f} | "
              f"{pooled('detection_accuracy'):.2f} | {'–' if recall is None else f'{recall:.2f}'} | {step:.2f} |")


if __name__ == "__main__":
    main()
