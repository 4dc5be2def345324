"""hypergoal-eval under each degradation of a camera perturbation level alone, then the whole level, to tell which
one hurts.

    python bench/eval_camera.py --level strong -- \\
        --bundle models/pick_place_gcbc --task pick_place --difficulty d0 --episodes 20 --out runs/diag/strong.json

Everything after "--" goes to hypergoal-eval unchanged; --out names the folder and file name of the reports: one
run per degradation the level (config/eval/perturbations.yaml) turns on, with --perturb NAME:LEVEL
(runs/diag/brightness/strong.json, ...), then the level itself with --perturb camera:LEVEL (runs/diag/camera/
strong.json). A report already there is kept (delete it to run the cell again). Ends with a table: success, auto
success and detection accuracy per run. One degradation of a level, or a value of your own, is a plain
hypergoal-eval run: hypergoal-eval ... --perturb blur:strong, --perturb brightness:0.15.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import hypergoal.evaluation.evaluate as evaluate
from hypergoal.perturbations import DEGRADATIONS, CameraPerturbation, load_level


def degradations_on(level: CameraPerturbation) -> list[str]:
    """The --perturb degradation names whose fields ``level`` sets away from off."""
    off = CameraPerturbation()
    return [name for name, fields in DEGRADATIONS.items() if any(getattr(level, f) != getattr(off, f) for f in fields)]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--level", default="standard", help="level of config/eval/perturbations.yaml (default standard)")
    args, rest = p.parse_known_args()
    rest = [a for a in rest if a != "--"]
    if "--out" not in rest or "--perturb" in rest:
        p.error("give hypergoal-eval's --out after --, and no --perturb (this script sets it)")
    at = rest.index("--out") + 1
    out = Path(rest[at])
    runs = [(name, f"{name}:{args.level}") for name in degradations_on(load_level(args.level))]
    runs.append(("camera", "camera" if args.level == "standard" else f"camera:{args.level}"))
    rows = []
    for folder, spec in runs:
        report = out.parent / folder / out.name
        if not report.exists():
            code = evaluate.main(rest[:at] + [str(report)] + rest[at + 1:] + ["--perturb", spec])
            if code != 0:
                return code
        r = json.loads(report.read_text())
        rows.append((spec, r["success_rate"], r["auto_success_rate"], r["detection_accuracy"], r["episodes"]))
    print("| --perturb | success | auto success | detection acc. | rollouts |\n| --- | --- | --- | --- | --- |")
    for spec, success, auto, accuracy, episodes in rows:
        print(f"| {spec} | {success:.2f} | {auto:.2f} | {accuracy:.2f} | {episodes} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
