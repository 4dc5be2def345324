"""The results table (like the method's Table 1) from hypergoal-eval reports named <task>_<variant>_<d>.

    python bench/results_table.py [--root docs/results] [--root runs/eval]

Reads <root>/<task>_<variant>_<d>.json (the reports bench/table_task.sh keeps in docs/results, committed) and
<root>/<task>_<variant>_<d>/report.json (hypergoal-eval's --out folders); a cell found twice takes the later root.

One row per (task, variant): success rate per difficulty, then auto-success, detection accuracy and recall pooled
over the difficulties, and the per-step compute median.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

# Run names: the chunk-8 models (config/train/task_chunk8.yaml) carry the bare variant name, "k1" marks the
# chunk-1 runs of config/train/task.yaml, "d0onlyk8" the previous session's pick_place-d0-only model.
ORDER = ["full", "gcbc", "goal", "hyperzero", "noshaping", "fullk1", "gcbck1", "goalk1", "hyperzerok1", "d0onlyk8"]
NAMES = {"full": "Hyper-GoalNet (full)", "gcbc": "GCBC", "goal": "Hyper-GoalNet G", "hyperzero": "HyperZero",
         "noshaping": "full without latent shaping", "fullk1": "Hyper-GoalNet (full), chunk 1",
         "gcbck1": "GCBC, chunk 1", "goalk1": "Hyper-GoalNet G, chunk 1", "hyperzerok1": "HyperZero, chunk 1",
         "d0onlyk8": "full, 200 d0 demos only (default.yaml)"}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", action="append", help="folder of reports (repeatable; default docs/results)")
    args = p.parse_args()
    cells = defaultdict(dict)
    for root in args.root or ["docs/results"]:
        for path in sorted(Path(root).glob("*.json")) + sorted(Path(root).glob("*/report.json")):
            r = json.loads(path.read_text())
            name = path.stem if path.name != "report.json" else path.parent.name
            variant = name[len(r["task"]) + 1:].rsplit("_", 1)[0]
            cells[(r["task"], variant)][r["difficulty"]] = r
    print("| task | model | d0 | d1 | d2 | auto success | detection acc. | detection recall | step ms |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    tasks = ["pick_place", "stack", "sweep", "drawer"]
    for (task, variant), by_d in sorted(cells.items(), key=lambda kv: (tasks.index(kv[0][0]) if kv[0][0] in tasks
                                                                       else 9, kv[0][0], ORDER.index(kv[0][1])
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
