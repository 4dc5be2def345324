"""hypergoal-grid: hypergoal-eval over every cell of tasks x difficulties x models, reports in the results folder.

    hypergoal-grid --tasks T [T ...] --models NAME=VARIANT|NAME=BUNDLE_DIR [...] [--difficulties d0 d1 d2]
                   [--episodes N] [--seed S] [--perturb SPEC] [--perturb-goal SPEC] [--max-steps N]
                   [--workers N] [--ray ADDRESS] [--out docs/results] [--force] [--json]
    hypergoal-grid --robustness --shipped [--tasks T ...] [--difficulties d0 d2] ...   # issue 18's table

A model is NAME=VARIANT, the bundle models/index.yaml ships for each task (as ``hypergoal-eval --variant``), or
NAME=BUNDLE_DIR, where ``{task}`` stands for the cell's task (``./full`` is a folder named like a variant); a bare
VARIANT means VARIANT=VARIANT. Every cell runs the same seeds, S to S + N - 1. Cell (task, NAME, d) is written to
<out>/<task>_<NAME>_<d>.json (perturbed: in a subfolder named after the perturbation, --perturb camera <out>/camera/,
--perturb camera:strong <out>/camera-strong/, with --perturb-goal camera <out>/camera-strong_goal-camera/), where
bench/results_table.py reads it: the JSON
report hypergoal-eval writes for the same arguments, through the same code, without its plots, plus
``bundle_sha256`` (the sha256 of the bundle's SHA256SUMS: which bundle it was). ``--shipped`` takes every model
models/index.yaml ships for each task (``--tasks`` default: every task it lists). ``--robustness`` runs, instead of
one perturbation, every row of the robustness table (hypergoal.evaluation.grid_robustness: clean, camera:mild,
camera, camera:strong, and the last two with the goal photo perturbed too; default difficulties d0 d2) into
<out>/<folder of the row>/ with ``--out`` default docs/results/robustness, where bench/robustness_table.py reads
them. Every bundle is verified for every task before the first rollout; a cell whose report is there already is
kept unless --force (an error if it is of other settings or another bundle), so a stopped grid resumes where it
stopped. Exit codes: 0 done, 1 a bad model or a report in the way, 2 usage,
130 Ctrl-C (the reports written so far are kept).
"""

from __future__ import annotations

import json
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from hypergoal.cli_util import (EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, make_parser, parse_args,
                                 positive_int, print_summary, run_cli)
from hypergoal.errors import HypergoalError, UsageError
from hypergoal.manifest import VARIANT_GRAPHS, read_manifest
from hypergoal.parallel import CLUSTER_EXTRA, ray_connection
from hypergoal.evaluation.compare import wilson_interval
from hypergoal.evaluation.evaluate import PERTURB_HELP, run_eval, write_report
from hypergoal.evaluation.grid_robustness import (ROBUSTNESS_DIFFICULTIES, ROBUSTNESS_FOLDER, ROWS, bundle_sha256,
                                                  shipped_tasks)
from hypergoal.perturbations import NO_PERTURB, Perturb, parse_perturb, perturb_folder
from hypergoal.runtime.goal import check_variant, default_bundle, shipped_bundles

DIFFICULTIES = ("d0", "d1", "d2")
#: a model's name goes into its reports' file names, where results_table.py reads it back
MODEL_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
#: the placeholder in NAME=BUNDLE_DIR replaced by each cell's task
TASK_PLACEHOLDER = "{task}"
#: what an existing report must share with the grid's cell to be kept in its place
SAME_CELL_KEYS = ("task", "difficulty", "episodes", "first_seed", "perturb", "perturb_goal")
#: what a report without one of those keys holds (written before the key was)
CELL_KEY_DEFAULTS = {"perturb": "none", "perturb_goal": "none"}
#: the report fields the summary table shows
SUMMARY_KEYS = ("episodes", "success_rate", "success_ci95", "auto_success_rate", "detection_accuracy",
                "detection_recall", "detection_precision")


class GridError(HypergoalError):
    """A model of the grid cannot be evaluated on one of its tasks, or a report in the way is not the cell's
    (exit code 1)."""


@dataclass(frozen=True)
class Model:
    """One model of the grid: a shipped ``variant`` (per task, from models/index.yaml) or a ``bundle`` folder
    (``{task}`` replaced by the task)."""

    name: str
    variant: str | None = None
    bundle: str | None = None

    def bundle_for(self, task: str) -> Path | str:
        return default_bundle(task, self.variant) if self.variant else self.bundle.replace(TASK_PLACEHOLDER, task)


@dataclass(frozen=True)
class Cell:
    task: str
    model: Model
    difficulty: str
    bundle: Path | str
    report: Path
    keep: bool  # its report is there already and is kept
    perturb: Perturb = NO_PERTURB
    perturb_goal: Perturb = NO_PERTURB


def parse_model(text: str) -> Model:
    """``NAME=VARIANT``, ``NAME=BUNDLE_DIR`` or a bare ``VARIANT``."""
    name, eq, value = text.partition("=")
    if not eq:
        if text in VARIANT_GRAPHS:
            return Model(text, variant=text)
        raise GridError(f"the model {text!r} is not NAME=VARIANT, NAME=BUNDLE_DIR or a bare variant "
                        f"({', '.join(VARIANT_GRAPHS)}); to evaluate the folder {text}, write NAME={text}.")
    if not MODEL_NAME.fullmatch(name):
        raise GridError(f"the model name {name!r} (in {text!r}) must be letters, digits, '-' and '_', starting with "
                        f"a letter or digit, since it goes into the reports' file names.")
    if not value:
        raise GridError(f"the model {name} names no variant or bundle folder; write {name}=VARIANT or "
                        f"{name}=BUNDLE_DIR.")
    return Model(name, variant=value) if value in VARIANT_GRAPHS else Model(name, bundle=value)


def report_path(out: Path, task: str, name: str, difficulty: str, folder: str | None) -> Path:
    """Where results_table.py looks for the cell's report; ``folder`` is ``perturb_folder``'s (None or "none":
    unperturbed, at the top of ``out``)."""
    return (out if folder in (None, "none") else out / folder) / f"{task}_{name}_{difficulty}.json"


def shipped_models(task: str) -> list[Model]:
    """Every model models/index.yaml ships for ``task``, named after its variant."""
    return [Model(variant, variant=variant) for variant in shipped_bundles(task)]


def plan(tasks: list[str], difficulties: list[str], models: list[Model] | None, out: Path, *, episodes: int,
         first_seed: int, perturb: Perturb = NO_PERTURB, perturb_goal: Perturb = NO_PERTURB,
         conditions: list[tuple[Perturb, Perturb]] | None = None, force: bool) -> list[Cell]:
    """The grid's cells, task by task, model by model (None: each task's shipped models), perturbation by
    perturbation (``conditions``, (live, goal) pairs; None: ``perturb`` and ``perturb_goal``), difficulty by
    difficulty, once every bundle has been found and verified for every task and every report already there found
    to be the cell's; else a GridError naming the first that is not."""
    from hypergoal.sim_bridge.tasks import TASKS

    conditions = conditions or [(perturb, perturb_goal)]
    for what, values in (("task", tasks), ("difficulty", difficulties),
                         ("model name", [m.name for m in models or []])):
        twice = sorted({v for v in values if values.count(v) > 1})
        if twice:
            raise UsageError(f"the {what} {twice[0]} is given twice; give each once.")
    for task in tasks:
        if task not in TASKS:
            raise UsageError(f"unknown task {task!r}; tasks are: {', '.join(TASKS)}.")
    if models is not None and not models:
        raise UsageError("no model given; give --models or --shipped.")
    for task in tasks:
        if models is None and not shipped_models(task):
            raise GridError(f"--shipped: models/index.yaml ships no model for {task}; leave {task} out of --tasks or "
                            f"give --models.")
    cells = []
    for task in tasks:
        for model in models if models is not None else shipped_models(task):
            bundle = _checked_bundle(model, task)
            sha256 = bundle_sha256(bundle)
            for live, goal in conditions:
                for difficulty in difficulties:
                    report = report_path(out, task, model.name, difficulty, perturb_folder(live, goal))
                    asked = dict(zip(SAME_CELL_KEYS, (task, difficulty, episodes, first_seed, live.name, goal.name)),
                                 bundle_sha256=sha256)
                    keep = report.exists() and not force and _check_kept(report, asked, bundle)
                    cells.append(Cell(task, model, difficulty, bundle, report, keep, live, goal))
    return cells


def _checked_bundle(model: Model, task: str) -> Path | str:
    """The model's bundle for ``task``, its manifest and files verified, holding the variant asked for and, where
    the manifest names the tasks it was trained on, trained on ``task``."""
    shipped = shipped_bundles(task)
    if model.variant and model.variant not in shipped:
        raise GridError(f"model {model.name} on {task}: no {model.variant} bundle ships for {task} (models/index.yaml "
                        f"lists: {', '.join(shipped) or 'none'}); give it as {model.name}=BUNDLE_DIR or leave {task} "
                        f"out of --tasks.")
    try:
        bundle = model.bundle_for(task)
        manifest = read_manifest(bundle)
        check_variant(model.variant, manifest.variant, bundle)
    except HypergoalError as err:
        raise GridError(f"model {model.name} on {task}: {err}") from None
    trained = (manifest.raw.get("training") or {}).get("tasks") or []
    if trained and task not in trained:
        hint = (f"give each task its own bundle ({model.name}=.../{TASK_PLACEHOLDER}_...)" if model.bundle
                else "fix models/index.yaml")
        raise GridError(f"model {model.name} on {task}: the bundle {bundle} was trained on {', '.join(trained)}, "
                        f"not {task}; {hint} or leave {task} out of --tasks.")
    return bundle


def _check_kept(report: Path, asked: dict, bundle: Path | str) -> bool:
    """True if ``report`` is the cell's (the same task, difficulty, episodes, first seed, perturbation and, where
    the report records it, bundle); a GridError if it is another's or unreadable."""
    try:
        found = json.loads(report.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        found = None
    if not isinstance(found, dict):
        raise GridError(f"{report} is there but is not a readable report; delete it or pass --force to evaluate "
                        f"the cell again.")
    differ = [k for k in SAME_CELL_KEYS if found.get(k, CELL_KEY_DEFAULTS.get(k)) != asked[k]]
    if differ:
        theirs = ", ".join(f"{k} {found.get(k, CELL_KEY_DEFAULTS.get(k))!r}" for k in differ)
        ours = ", ".join(f"{k} {asked[k]!r}" for k in differ)
        raise GridError(f"{report} holds {theirs} where this grid's cell has {ours}; pass --force to replace it or "
                        f"give another --out.")
    if found.get("bundle_sha256", asked["bundle_sha256"]) != asked["bundle_sha256"]:
        raise GridError(f"{report} is the report of another bundle than the one at {bundle} now (its SHA256SUMS "
                        f"differs); pass --force to evaluate this one or give another --out.")
    return True


def _row(cell: Cell, report: dict) -> dict:
    row = {"task": cell.task, "model": cell.model.name, "difficulty": cell.difficulty, "bundle": str(cell.bundle),
           "report": str(cell.report), "status": "kept" if cell.keep else "evaluated",
           **{k: report.get(k) for k in SUMMARY_KEYS}}
    if row["success_ci95"] is None:  # a report from before hypergoal-eval wrote the interval
        row["success_ci95"] = list(wilson_interval(round(row["success_rate"] * row["episodes"]), row["episodes"]))
    return row


def format_table(rows: list[dict]) -> list[str]:
    """The summary table, one line per cell, columns aligned."""
    fmt = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731
    table = [("task", "model", "d", "episodes", "success (95 % CI)", "auto", "recall", "report")]
    for r in rows:
        low, high = r["success_ci95"]
        table.append((r["task"], r["model"], r["difficulty"], str(r["episodes"]),
                      f"{fmt(r['success_rate'])} ({fmt(low)}-{fmt(high)})", fmt(r["auto_success_rate"]),
                      fmt(r["detection_recall"]), r["report"] + (" (kept)" if r["status"] == "kept" else "")))
    widths = [max(len(line[i]) for line in table) for i in range(len(table[0]))]
    return ["  ".join(v.ljust(w) for v, w in zip(line, widths)).rstrip() for line in table]


def _main(argv: list[str] | None) -> int:
    p = make_parser("hypergoal-grid", __doc__.splitlines()[0],
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED),
                    meanings={EXIT_OK: "done: every cell has its report",
                              EXIT_INTERRUPTED: "stopped with Ctrl-C; finished cells keep their reports and the same "
                                                "command goes on from there"})
    p.add_argument("--tasks", nargs="+", metavar="TASK", help="simulated tasks, one row group each (with --shipped: "
                                                              "default every task models/index.yaml lists)")
    p.add_argument("--difficulties", nargs="+", choices=DIFFICULTIES, default=None, metavar="D",
                   help=f"d0, d1 and/or d2 (default: all three; with --robustness {' '.join(ROBUSTNESS_DIFFICULTIES)})")
    models = p.add_mutually_exclusive_group(required=True)
    models.add_argument("--models", nargs="+", metavar="NAME=VARIANT|NAME=BUNDLE_DIR",
                        help=f"VARIANT ({', '.join(VARIANT_GRAPHS)}): the bundle models/index.yaml ships for each "
                             f"task; BUNDLE_DIR: a folder, {TASK_PLACEHOLDER} in it replaced by the task; NAME names "
                             f"the reports; a bare VARIANT is VARIANT=VARIANT")
    models.add_argument("--shipped", action="store_true",
                        help="every model models/index.yaml ships for each task, named after its variant")
    p.add_argument("--robustness", action="store_true",
                   help=f"every row of the robustness table ({'; '.join(r.label for r in ROWS)}) instead of one "
                        f"--perturb; reports in <out>/<row's folder>/, --out default docs/results/{ROBUSTNESS_FOLDER} "
                        f"(bench/robustness_table.py reads them)")
    p.add_argument("--episodes", type=positive_int, default=50, help="rollouts per cell")
    p.add_argument("--seed", type=int, default=10000, help="first seed of every cell; keep clear of the training "
                                                           "seeds")
    p.add_argument("--max-steps", type=positive_int, default=None, help="episode limit in ticks (default: the "
                                                                        "sim's)")
    p.add_argument("--perturb", default="none", metavar="SPEC",
                   help=f"as hypergoal-eval's: {PERTURB_HELP}; reports go to a subfolder named after it "
                        f"(camera: <out>/camera/, camera:strong: <out>/camera-strong/)")
    p.add_argument("--perturb-goal", default="none", metavar="SPEC",
                   help="the goal image taken under other conditions, as hypergoal-eval's; the subfolder's name "
                        "ends in _goal-<SPEC>")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="worker processes sharing each cell's rollouts (as hypergoal-eval's)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help=f"run the rollouts as Ray tasks on the cluster at ADDRESS, one connection for the whole "
                        f"grid; needs {CLUSTER_EXTRA}")
    p.add_argument("--out", type=Path, default=None, help="results folder (default docs/results; with --robustness "
                                                            f"docs/results/{ROBUSTNESS_FOLDER})")
    p.add_argument("--force", action="store_true", help="evaluate cells whose report is there already again")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    args = parse_args(p, argv)
    if args.tasks is None and not args.shipped:
        raise UsageError("give --tasks (or --shipped, whose default is every task models/index.yaml lists).")
    if args.robustness and (args.perturb, args.perturb_goal) != ("none", "none"):
        raise UsageError("--robustness runs every row of the robustness table; leave out --perturb and "
                         "--perturb-goal, or leave out --robustness to run one perturbation.")
    models = None if args.shipped else [parse_model(text) for text in args.models]
    tasks = args.tasks or shipped_tasks()
    difficulties = args.difficulties or list(ROBUSTNESS_DIFFICULTIES if args.robustness else DIFFICULTIES)
    args.out = args.out or Path("docs/results") / (ROBUSTNESS_FOLDER if args.robustness else "")
    conditions = ([row.perturbations() for row in ROWS] if args.robustness
                  else [(parse_perturb(args.perturb), parse_perturb(args.perturb_goal))])
    cells = plan(tasks, difficulties, models, args.out, episodes=args.episodes, first_seed=args.seed,
                 conditions=conditions, force=args.force)
    start, rows = time.monotonic(), []
    try:
        with ray_connection(args.ray):
            for k, cell in enumerate(cells, 1):
                where = f"[{k}/{len(cells)}] {cell.task} {cell.model.name} {cell.difficulty}{_perturbed(cell)}"
                if cell.keep:
                    print(f"{where}: kept {cell.report}", file=sys.stderr)
                    rows.append(_row(cell, json.loads(cell.report.read_text())))
                    continue
                print(f"{where} -> {cell.report}", file=sys.stderr)
                run = run_eval(cell.bundle, cell.task, cell.difficulty, args.seed, args.episodes,
                               variant=cell.model.variant, max_steps=args.max_steps, perturb=cell.perturb,
                               perturb_goal=cell.perturb_goal,
                               progress=not args.no_progress, workers=args.workers, ray_address=args.ray)
                write_report(cell.report, run, extras=False)
                rows.append(_row(cell, {**run.header, **run.summary}))
    except KeyboardInterrupt:
        done = sum(c.report.exists() for c in cells)
        print(f"interrupted; {done} of {len(cells)} reports are in {args.out}, and the same command goes on from "
              f"there.", file=sys.stderr)
        return EXIT_INTERRUPTED
    kept = sum(r["status"] == "kept" for r in rows)
    seconds = round(time.monotonic() - start, 1)
    total = f"{len(rows)} cell" + "s" * (len(rows) != 1)
    lines = [*format_table(rows), f"{total}: {len(rows) - kept} evaluated, {kept} kept (their reports were there; "
                                  f"--force evaluates them again), {seconds:.0f} s -> {args.out}"]
    print_summary(lines, {"out": str(args.out), "seconds": seconds, "evaluated": len(rows) - kept, "kept": kept,
                          "cells": rows}, args.json)
    return 0


def _perturbed(cell: Cell) -> str:
    """" camera:strong, goal camera" for the progress line; "" unperturbed."""
    words = ([cell.perturb.name] if cell.perturb.camera else []) + \
        ([f"goal {cell.perturb_goal.name}"] if cell.perturb_goal.camera else [])
    return f" ({', '.join(words)})" if words else ""


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
