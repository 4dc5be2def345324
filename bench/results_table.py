"""The results table (like the method's Table 1) from hypergoal-eval reports named <task>_<variant>_<d>.

    python bench/results_table.py [--root docs/results] [--root runs/eval]

Reads <root>/**/<task>_<variant>_<d>.json (the reports bench/table_task.sh keeps in docs/results, committed) and
<root>/**/<task>_<variant>_<d>/report.json (hypergoal-eval's --out folders); a cell found twice takes the later root.
Reports of a --perturb run (docs/results/camera/, docs/results/camera-strong/, ...) fill a robustness column of their
own, named after the difficulty and the perturbation: "d0, camera" (the standard level), "d0, camera:strong", and with
--perturb-goal "d0, camera:strong, goal camera". The shipped models' robustness reports (<root>/robustness/, from
hypergoal-grid --robustness) are bench/robustness_table.py's, left out here.

One row per (task, variant): success rate per difficulty, then auto-success, detection accuracy, recall and
precision pooled over the unperturbed difficulties, and the per-step compute median.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

from hypergoal.evaluation.grid_robustness import ROBUSTNESS_FOLDER
from hypergoal.sim_bridge.tasks import MANIPULATION_TASKS

# Run names: the chunk-8 models (config/train/task_chunk8.yaml) carry the bare variant name, "k1" marks the
# chunk-1 runs of config/train/task.yaml, "d0onlyk8" the pick_place model trained on 200 d0 demos only (default.yaml); the gcbc<...>
# rows are the levers tried on GCBC (docs/results.md, "What was tried"); "...cal" the same bundle exported again with the goal
# threshold calibration of export/calibrate.py as it is now (at rest, 60 demos spread over every file); "...sharp"
# the models on the encoder of config/train/task_chunk8_sharp.yaml (learned keypoint gain, cube weighted 5x);
# "...eps" the same bundle exported again with the goal threshold chosen in closed loop (bench/epsilon_closed_loop.py);
# "...s1" the same recipe with training seed 1 (the others: seed 0), "...18" with 18 instead of 12 policy epochs;
# "...aug" the camera-augmented recipe (config/train/task_chunk8_sharp_aug.yaml), one encoder for the three variants;
# "...strong" its strong-level augmentation (config/train/stack_strong.yaml), "...strongfinal" the same with half the
# goals the demo's last frame (stack_strong_final.yaml), one encoder for the three.
# The reports in docs/results/arm_limits/ (shipped bundles again with the arm-side limits on, d0) have their own
# table in docs/results.md and are left out here, as are the robustness grid's.
ORDER = ["gcbcstrong", "gcbcstrongs1", "goalstrong", "goalstrongs1", "goalstrongfinal", "goalaug", "fullaug", "gcbcaug", "fullsharps1", "fullsharp", "fullsharp18", "gcbcsharp", "gcbcsharps1", "gcbcsharps2", "goalsharp",
         "hyperzerosharp", "noshapingsharp", "gcbcsharp2200e48eps",
         "gcbcsharp2200e48", "gcbcsharpeps", "full", "gcbc", "gcbccal", "goal", "hyperzero", "noshaping", "gcbcmisscal", "gcbcmiss", "gcbcmiss12",
         "gcbc2200e48cal", "gcbc2200e48", "gcbce48cal", "gcbc1400e48", "gcbc1400", "gcbc2200", "gcbce48", "gcbcpre12",
         "gcbccam", "fullk1", "gcbck1", "goalk1", "hyperzerok1", "d0onlyk8"]
NAMES = {"gcbcstrong": "**GCBC, strong camera augmentation** (stack_strong.yaml; pick_place task_chunk8_sharp_aug_strong.yaml)",
         "gcbcstrongs1": "GCBC, strong camera augmentation, training seed 1",
         "goalstrong": "**Hyper-GoalNet G, strong camera augmentation**",
         "goalstrongs1": "Hyper-GoalNet G, strong camera augmentation, training seed 1",
         "goalstrongfinal": "Hyper-GoalNet G, strong camera augmentation, half the goals final (stack_strong_final.yaml)",
         "goalaug": "**Hyper-GoalNet G, camera-augmented recipe** (task_chunk8_sharp_aug.yaml)",
         "fullaug": "**Hyper-GoalNet (full), camera-augmented recipe**",
         "gcbcaug": "**GCBC, camera-augmented recipe**",
         "fullsharp": "**Hyper-GoalNet (full), cube-locating encoder** (task_chunk8_sharp.yaml)",
         "fullsharps1": "**Hyper-GoalNet (full), cube-locating encoder, training seed 1** (`--seed 1`)",
         "fullsharp18": "Hyper-GoalNet (full), cube-locating encoder, 18 policy epochs",
         "gcbcsharp": "**GCBC, cube-locating encoder** (task_chunk8_sharp*.yaml)",
         "gcbcsharps1": "GCBC, cube-locating encoder, training seed 1",
         "gcbcsharps2": "GCBC, cube-locating encoder, training seed 2",
         "gcbcsharp2200e48": "GCBC, cube-locating encoder, 2200 demos (recovery data), 48 policy epochs",
         "gcbcsharp2200e48eps": "**GCBC, cube-locating encoder, 2200 demos (recovery data), 48 policy epochs, "
                                "goal threshold chosen in closed loop**",
         "gcbcsharpeps": "**GCBC, cube-locating encoder, goal threshold chosen in closed loop**",
         "goalsharp": "**Hyper-GoalNet G, cube-locating encoder**",
         "hyperzerosharp": "**HyperZero, cube-locating encoder**",
         "noshapingsharp": "**full without latent shaping, cube-locating encoder** (task_noshaping_sharp.yaml)",
         "full": "Hyper-GoalNet (full)", "gcbc": "GCBC", "goal": "Hyper-GoalNet G", "hyperzero": "HyperZero",
         "noshaping": "full without latent shaping", "fullk1": "Hyper-GoalNet (full), chunk 1",
         "gcbck1": "GCBC, chunk 1", "goalk1": "Hyper-GoalNet G, chunk 1", "hyperzerok1": "HyperZero, chunk 1",
         "d0onlyk8": "full, 200 d0 demos only (default.yaml)", "gcbc1400": "GCBC, 1400 demos",
         "gcbc2200": "GCBC, 2200 demos", "gcbc2200e48": "GCBC, 2200 demos, 48 policy epochs",
         "gcbce48": "GCBC, 48 policy epochs",
         "gcbcmiss": "GCBC, 2200 demos (~400 recover from a missed grasp), 48 policy epochs",
         "gcbcpre12": "GCBC, encoder pretrained 6 + 6 epochs",
         "gcbcmisscal": "GCBC, as the row below, goal threshold recalibrated",
         "gcbc2200e48cal": "GCBC, 2200 demos, 48 policy epochs, goal threshold recalibrated",
         "gcbc1400e48": "GCBC, 1400 demos, 48 policy epochs",
         "gcbccal": "GCBC, goal threshold recalibrated",
         "gcbce48cal": "GCBC, 48 policy epochs, goal threshold recalibrated",
         "gcbcmiss12": "GCBC, 2200 demos (~400 recover from a missed grasp), 12 policy epochs",
         "gcbccam": "GCBC, own encoder pretrained with photometric augmentation (task_chunk8_camera.yaml)"}


def column(report: dict) -> str:
    """The table column of a report: its difficulty, then its --perturb and --perturb-goal when not none (a
    report without those keys ran unperturbed)."""
    live, goal = report.get("perturb", "none"), report.get("perturb_goal", "none")
    return ", ".join([report["difficulty"]] + ([live] if live != "none" else []) +
                     ([f"goal {goal}"] if goal != "none" else []))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", action="append", help="folder of reports (repeatable; default docs/results)")
    args = p.parse_args()
    cells = defaultdict(dict)
    for root in args.root or ["docs/results"]:
        for path in sorted(Path(root).glob("**/*.json")):
            if path.relative_to(root).parts[0] in (ROBUSTNESS_FOLDER, "arm_limits"):  # tables of their own
                continue
            r = json.loads(path.read_text())
            if "rollouts" not in r:  # not a hypergoal-eval report (docs/results/tabletop_expert/: the experts')
                continue
            name = path.stem if path.name != "report.json" else path.parent.name
            variant = name[len(r["task"]) + 1:].rsplit("_", 1)[0]
            cells[(r["task"], variant)][column(r)] = r
    columns = ["d0", "d1", "d2", *sorted({c for by_d in cells.values() for c in by_d if "," in c})]
    print(f"| task | model | {' | '.join(columns)} | auto success | detection acc. | detection recall | "
          f"detection precision | step ms |")
    print("| --- " * (len(columns) + 7) + "|")
    def row_order(cell):
        (task, variant), _ = cell
        return (MANIPULATION_TASKS.index(task) if task in MANIPULATION_TASKS else len(MANIPULATION_TASKS), task,
                ORDER.index(variant) if variant in ORDER else len(ORDER))

    for (task, variant), by_d in sorted(cells.items(), key=row_order):
        rates = [f"{by_d[c]['success_rate']:.2f}" if c in by_d else "–" for c in columns]
        reps = [r for c, r in by_d.items() if "," not in c]
        if not reps:
            continue
        n = sum(r["episodes"] for r in reps)
        pooled = lambda key: sum(r[key] * r["episodes"] for r in reps) / n  # noqa: E731
        detected = sum((r["detection_recall"] or 0) * r["success_rate"] * r["episodes"] for r in reps)
        env_ok = sum(r["success_rate"] * r["episodes"] for r in reps)
        auto_ok = sum(r["auto_success_rate"] * r["episodes"] for r in reps)
        ratio = lambda num, den: "–" if not den else f"{num / den:.2f}"  # noqa: E731
        step = sorted(r["step_ms_median"] for r in reps)[len(reps) // 2]
        print(f"| {task} | {NAMES.get(variant, variant)} | {' | '.join(rates)} | {pooled('auto_success_rate'):.2f} | "
              f"{pooled('detection_accuracy'):.2f} | {ratio(detected, env_ok)} | {ratio(detected, auto_ok)} | "
              f"{step:.2f} |")

if __name__ == "__main__":
    main()
