"""The robustness table of every shipped model (issue 18): success, goal detection accuracy and recall with Wilson
95 % intervals per row of the robustness grid and difficulty, then each issue bar met or not.

    python bench/robustness_table.py [--root docs/results/robustness]

Reads <root>/**/<task>_<variant>_<d>.json, what ``hypergoal-grid --robustness --shipped`` writes, for every
(task, variant) models/index.yaml ships; the rows, difficulties and bars are hypergoal.evaluation.grid_robustness's.
A report counts only when its ``bundle_sha256`` is the sha256 of the shipped bundle's SHA256SUMS now, so a report of
a bundle since replaced, or one that does not say which bundle it was, is listed under the tables and its cell
shows "–", as does a cell never run: no figure is carried over from another model. A cell of other than 50
rollouts or seeds other than 10000+ says so: "(n 2)", "(seed 500)".
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

from hypergoal.evaluation.compare import wilson_interval
from hypergoal.evaluation.grid_robustness import (BARS, ROBUSTNESS_DIFFICULTIES, ROBUSTNESS_EPISODES, ROWS, Bar,
                                                  bundle_sha256, row_of, shipped_tasks)
from hypergoal.runtime.goal import shipped_bundles

DEFAULT_ROOT = Path("docs/results/robustness")
FIRST_SEED = 10000
#: the cell's columns per difficulty: (heading, metric)
METRICS = (("success", "success_rate"), ("detection acc.", "detection_accuracy"),
           ("recall", "detection_recall"))
MISSING = "–"


@dataclass(frozen=True)
class Count:
    """``hits`` of ``n`` (rollouts, or successes for recall)."""

    hits: int
    n: int

    @property
    def rate(self) -> float:
        return self.hits / self.n

    def text(self) -> str:
        low, high = wilson_interval(self.hits, self.n)
        return f"{self.rate:.2f} [{low:.2f}, {high:.2f}]"


def counts(report: dict) -> dict[str, Count | None]:
    """Success, detection accuracy and recall of a report as counts, from its rollouts (None: recall without any
    success)."""
    rollouts = report["rollouts"]
    env = [bool(r["env_success"]) for r in rollouts]
    auto = [bool(r["auto_success"]) for r in rollouts]
    successes = sum(env)
    return {"success_rate": Count(successes, len(env)),
            "detection_accuracy": Count(sum(e == a for e, a in zip(env, auto)), len(env)),
            "detection_recall": Count(sum(e and a for e, a in zip(env, auto)), successes) if successes else None}


def load_cells(root: Path) -> tuple[dict[tuple, dict], list[str]]:
    """(task, variant, row label, difficulty) -> report for every report of a shipped bundle as it is now, and a
    line per report left out for being of another bundle or of none known."""
    shipped = {(task, variant): bundle_sha256(folder) for task in shipped_tasks()
               for variant, folder in shipped_bundles(task).items()}
    cells, left_out = {}, []
    for path in sorted(root.glob("**/*.json")):
        report = json.loads(path.read_text())
        task, difficulty = report.get("task"), report.get("difficulty")
        variant = path.stem[len(f"{task}_"):].rsplit("_", 1)[0]
        row = row_of(report.get("perturb", "none"), report.get("perturb_goal", "none"))
        if (task, variant) not in shipped or row is None or difficulty not in ROBUSTNESS_DIFFICULTIES:
            continue
        found = report.get("bundle_sha256")
        if found != shipped[(task, variant)]:
            why = ("does not say which bundle it was (no bundle_sha256)" if found is None
                   else "is of another bundle than the one shipped now")
            left_out.append(f"{path} {why}")
            continue
        cells[(task, variant, row.label, difficulty)] = report
    return cells, left_out


def cell_text(report: dict | None, metric: str) -> str:
    if report is None:
        return MISSING
    count = counts(report)[metric]
    tags = ([f"n {report['episodes']}"] if report["episodes"] != ROBUSTNESS_EPISODES else []) + \
        ([f"seed {report['first_seed']}"] if report.get("first_seed") != FIRST_SEED else [])
    return (count.text() if count else f"{MISSING} (no success)") + (f" ({', '.join(tags)})" if tags else "")


def bar_text(bar: Bar, cells: dict, task: str, variant: str) -> str:
    """"met (0.96)" / "not met (0.80)" on the lowest of the bar's cells ("0.80, n 2": a cell of fewer rollouts than
    the grid's), or "–" naming the cells not run."""
    reports = {d: cells.get((task, variant, bar.row, d)) for d in bar.difficulties}
    missing = [d for d, r in reports.items() if r is None]
    if missing:
        return MISSING if len(missing) == len(reports) else f"{MISSING} ({' '.join(missing)} not run)"
    lowest = min(counts(r)[bar.metric].rate for r in reports.values())
    fewest = min(r["episodes"] for r in reports.values())
    value = f"{lowest:.2f}" + (f", n {fewest}" if fewest != ROBUSTNESS_EPISODES else "")
    return f"met ({value})" if lowest >= bar.minimum else f"**not met** ({value})"


def tables(cells: dict) -> list[str]:
    """The cell table (one line per shipped model and row) and the bar table (one line per shipped model)."""
    models = [(task, variant) for task in shipped_tasks() for variant in shipped_bundles(task)]
    heads = [f"{d} {head}" for d in ROBUSTNESS_DIFFICULTIES for head, _ in METRICS]
    lines = [f"| task | model | camera | {' | '.join(heads)} |", "| --- " * (len(heads) + 3) + "|"]
    for task, variant in models:
        for row in ROWS:
            texts = [cell_text(cells.get((task, variant, row.label, d)), metric)
                     for d in ROBUSTNESS_DIFFICULTIES for _, metric in METRICS]
            lines.append(f"| {task} | {variant} | {row.label} | {' | '.join(texts)} |")
    lines += ["", f"| task | model | {' | '.join(bar.label for bar in BARS)} |", "| --- " * (len(BARS) + 2) + "|"]
    lines += [f"| {task} | {variant} | {' | '.join(bar_text(bar, cells, task, variant) for bar in BARS)} |"
              for task, variant in models]
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", type=Path, default=None,
                   help=f"folder of robustness reports (default {DEFAULT_ROOT}; before any is written there, every "
                        f"cell shows –)")
    args = p.parse_args(argv)
    if args.root is not None and not args.root.is_dir():
        print(f"error: no folder {args.root}; give the --out of hypergoal-grid --robustness.", file=sys.stderr)
        return 2
    root = args.root or DEFAULT_ROOT
    cells, left_out = load_cells(root) if root.is_dir() else ({}, [])
    print("\n".join(tables(cells)))
    if left_out:
        print("\nLeft out (their cells show –):\n" + "\n".join(f"- {line}" for line in left_out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
