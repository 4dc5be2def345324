"""hypergoal-grid: every cell's report is the one a single hypergoal-eval run writes, named for results_table.py; a
stopped grid resumes; a bad model stops the grid before anything runs. Real processes, real simulator."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hypergoal.export.bundle import export_bundle
from hypergoal.digests import sha256_file
from hypergoal.evaluation.grid import Model, parse_model, report_path
from tests.bundle_edit import edit_manifest
from tests.export_fixtures import make_checkpoint

#: the report fields that are timings, so differ from run to run
TIMING_KEYS = {"seconds", "step_ms_median", "step_ms_p99"}
TASKS = ["reach", "pick_place"]
CELL = ["--difficulties", "d0", "--episodes", "2", "--seed", "10000", "--max-steps", "5", "--no-progress"]


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """A shipped goal-variant bundle for both tasks (in a models/index.yaml of its own) and a gcbc bundle folder."""
    root = tmp_path_factory.mktemp("grid")
    for seed, variant in enumerate(("goal", "gcbc")):
        export_bundle(make_checkpoint(root / f"{variant}.pt", variant, seed=seed), root / variant, epsilon=1e-6,
                      log=lambda *_: None)
    shutil.copytree(root / "goal", root / "models" / "goal_shipped")
    (root / "models" / "index.yaml").write_text(yaml.safe_dump({t: {"goal": "goal_shipped"} for t in TASKS}))
    return root


@pytest.fixture(scope="module")
def env(models):
    return {**os.environ, "HYPERGOAL_MODELS": str(models / "models")}


def grid(env, out, *args):
    return subprocess.run([sys.executable, "-m", "hypergoal.evaluation.grid", "--out", str(out), *args],
                          capture_output=True, text=True, timeout=300, env=env)


def grid_args(models, tasks=TASKS):
    return ["--tasks", *tasks, "--models", "g=goal", f"gc={models / 'gcbc'}", *CELL]


def report(path):
    return {k: v for k, v in json.loads(Path(path).read_text()).items() if k not in TIMING_KEYS}


@pytest.fixture(scope="module")
def first_grid(models, env, tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    proc = grid(env, out, *grid_args(models), "--json")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout)  # exactly one JSON document on stdout


def test_each_cell_is_the_report_hypergoal_eval_writes(models, env, first_grid, tmp_path):
    out, summary = first_grid
    names = [f"{t}_{m}_d0.json" for t in TASKS for m in ("g", "gc")]
    assert sorted(p.name for p in out.iterdir()) == sorted(names)  # the JSON reports only, nowhere else
    assert [(c["task"], c["model"], c["status"]) for c in summary["cells"]] == [
        (t, m, "evaluated") for t in TASKS for m in ("g", "gc")]
    assert summary["evaluated"] == 4 and summary["kept"] == 0
    for task in TASKS:
        for name, how in (("g", ["--variant", "goal"]), ("gc", ["--bundle", str(models / "gcbc")])):
            single = tmp_path / f"{task}_{name}" / "report.json"
            proc = subprocess.run([sys.executable, "-m", "hypergoal.evaluation.evaluate", *how, "--task", task,
                                   "--difficulty", "d0", "--episodes", "2", "--seed", "10000", "--max-steps", "5",
                                   "--out", str(single), "--no-progress"], capture_output=True, text=True,
                                  timeout=300, env=env)
            assert proc.returncode == 0, proc.stderr
            in_grid = report(out / f"{task}_{name}_d0.json")
            shipped = models / ("models/goal_shipped" if name == "g" else "gcbc")
            assert in_grid["bundle_sha256"] == sha256_file(shipped / "SHA256SUMS")  # which bundle it was
            trained = yaml.safe_load((shipped / "manifest.yaml").read_text())["checkpoint"]["seed"]
            assert isinstance(trained, int) and in_grid["training_seed"] == trained  # and its training seed
            assert in_grid == report(single)  # hypergoal-eval records it too
            assert [r["seed"] for r in in_grid["rollouts"]] == [10000, 10001] and in_grid["perturb"] == "none"
    assert report(out / "reach_g_d0.json")["variant"] == "goal"
    assert report(out / "reach_gc_d0.json")["variant"] == "gcbc"
    assert report(out / "reach_g_d0.json")["rollouts"] != report(out / "reach_gc_d0.json")["rollouts"]


def test_a_stopped_grid_resumes_and_force_evaluates_again(models, env, first_grid, tmp_path):
    out = tmp_path / "results"
    shutil.copytree(first_grid[0], out)
    (out / "pick_place_g_d0.json").unlink()  # the cell a killed grid did not reach
    marked = json.loads((out / "reach_gc_d0.json").read_text())
    (out / "reach_gc_d0.json").write_text(json.dumps({**marked, "marker": 1}))
    proc = grid(env, out, *grid_args(models), "--json")
    assert proc.returncode == 0, proc.stderr
    status = {(c["task"], c["model"]): c["status"] for c in json.loads(proc.stdout)["cells"]}
    assert status == {("reach", "g"): "kept", ("reach", "gc"): "kept", ("pick_place", "g"): "evaluated",
                      ("pick_place", "gc"): "kept"}
    assert json.loads((out / "reach_gc_d0.json").read_text())["marker"] == 1
    assert report(out / "pick_place_g_d0.json") == report(first_grid[0] / "pick_place_g_d0.json")

    proc = grid(env, out, "--tasks", "reach", "--models", f"gc={models / 'gcbc'}", *CELL, "--force")
    assert proc.returncode == 0, proc.stderr
    assert "reach  gc     d0  2         0.00 (0.00-0.66)" in proc.stdout  # the summary table
    assert report(out / "reach_gc_d0.json") == report(first_grid[0] / "reach_gc_d0.json")  # marker gone

    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = grid(env, out, *grid_args(models), "--episodes", "3")  # the reports there are of 2 episodes
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        f"error: {out / 'reach_g_d0.json'} holds episodes 2 where this grid's cell has episodes 3; pass --force to "
        f"replace it or give another --out."]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_bad_model_is_one_sentence_before_anything_runs(models, env, tmp_path):
    """Each bad model is listed after a good one, and fails on the second task only: no cell may have run."""
    per_task = tmp_path / "per_task"
    per_task.mkdir()
    shutil.copytree(models / "gcbc", per_task / "reach")  # none for pick_place
    changed = tmp_path / "changed" / "pick_place"
    for folder in (changed, changed.with_name("reach")):
        shutil.copytree(models / "gcbc", folder)
    onnx = next(changed.glob("*.onnx"))
    data = bytearray(onnx.read_bytes())
    data[-1] ^= 1
    onnx.write_bytes(bytes(data))
    other = tmp_path / "other"
    shutil.copytree(models / "gcbc", other)
    edit_manifest(other, lambda m: m["training"].update(tasks=["reach"]))
    cases = {
        f"x={per_task}/{{task}}": f"model x on pick_place: no bundle folder at {per_task / 'pick_place'}; give the "
                                  f"folder hypergoal-export wrote.",
        f"x={tmp_path / 'changed'}/{{task}}": f"model x on pick_place: {onnx} does not match the sha256 in "
                                              f"SHA256SUMS (changed or corrupted); copy the bundle again or "
                                              f"re-export it.",
        f"x={other}": f"model x on pick_place: the bundle {other} was trained on reach, not pick_place; give each "
                      f"task its own bundle (x=.../{{task}}_...) or leave pick_place out of --tasks.",
        "x=full": "model x on reach: no full bundle ships for reach (models/index.yaml lists: goal); give it as "
                  "x=BUNDLE_DIR or leave reach out of --tasks.",
    }
    for spec, sentence in cases.items():
        out = tmp_path / "results"
        proc = grid(env, out, "--tasks", *TASKS, "--models", "g=goal", spec, *CELL)
        assert proc.returncode == 1, (spec, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        assert lines == [f"error: {sentence}"], spec
        assert not out.exists(), spec


def test_perturbed_reports_go_under_camera(models, env, tmp_path):
    out = tmp_path / "results"
    args = ["--tasks", "reach", "--models", f"gc={models / 'gcbc'}", "--difficulties", "d0", "--episodes", "1",
            "--max-steps", "4", "--perturb", "camera", "--no-progress"]
    proc = grid(env, out, *args)
    assert proc.returncode == 0, proc.stderr
    assert [p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()] == ["camera/reach_gc_d0.json"]
    single = tmp_path / "single.json"
    proc = subprocess.run([sys.executable, "-m", "hypergoal.evaluation.evaluate", "--bundle", str(models / "gcbc"),
                           "--task", "reach", "--difficulty", "d0", "--episodes", "1", "--max-steps", "4",
                           "--perturb", "camera", "--out", str(single), "--no-progress"], capture_output=True,
                          text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    in_grid = report(out / "camera" / "reach_gc_d0.json")
    assert in_grid["bundle_sha256"] == sha256_file(models / "gcbc" / "SHA256SUMS")
    assert in_grid == report(single) and in_grid["perturb"] == "camera"


def test_levels_and_the_goal_perturbation_name_the_folder_and_older_reports_are_kept(models, env, tmp_path):
    out = tmp_path / "results"
    args = ["--tasks", "reach", "--models", f"gc={models / 'gcbc'}", "--difficulties", "d0", "--episodes", "1",
            "--max-steps", "4", "--no-progress"]
    proc = grid(env, out, *args, "--perturb", "camera:strong", "--perturb-goal", "camera")
    assert proc.returncode == 0, proc.stderr
    assert [p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()] == \
        ["camera-strong_goal-camera/reach_gc_d0.json"]
    written = report(out / "camera-strong_goal-camera" / "reach_gc_d0.json")
    assert written["perturb"] == "camera:strong" and written["perturb_goal"] == "camera"
    assert written["perturb_level"] == "strong" and written["goal_perturb_level"] == "standard"
    # a report from before --perturb-goal (no such key, as docs/results/camera/*.json) is the unperturbed goal's
    older = {k: v for k, v in written.items() if not k.startswith(("perturb_goal", "goal_"))}
    (out / "camera").mkdir()
    (out / "camera" / "reach_gc_d0.json").write_text(json.dumps({**older, "perturb": "camera"}))
    proc = grid(env, out, *args, "--perturb", "camera", "--json")
    assert proc.returncode == 0, proc.stderr
    assert [c["status"] for c in json.loads(proc.stdout)["cells"]] == ["kept"]
    proc = grid(env, out, *args, "--perturb", "camera", "--perturb-goal", "camera:wild")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == ["error: unknown camera perturbation level 'wild'; the levels are: "
                                                "mild, standard, strong (config/eval/perturbations.yaml)."]


def test_model_specs():
    assert parse_model("gcbc") == Model("gcbc", variant="gcbc")
    assert parse_model("cal=goal") == Model("cal", variant="goal")
    folder = parse_model("full2=runs/bundles/{task}_full2")
    assert folder == Model("full2", bundle="runs/bundles/{task}_full2")
    assert folder.bundle_for("stack") == "runs/bundles/stack_full2"
    assert parse_model("x=./full").bundle == "./full"
    assert report_path(Path("docs/results"), "stack", "full2", "d1", "none") == Path("docs/results/stack_full2_d1.json")
    assert report_path(Path("r"), "stack", "full2", "d0", "camera") == Path("r/camera/stack_full2_d0.json")
    assert report_path(Path("r"), "stack", "full2", "d0", None) == Path("r/stack_full2_d0.json")


#: the robustness grid's folders, row by row (clean at the top of --out)
ROBUSTNESS_FILES = ["reach_goal_d0.json", "camera-mild/reach_goal_d0.json", "camera/reach_goal_d0.json",
                    "camera-strong/reach_goal_d0.json", "camera_goal-camera/reach_goal_d0.json",
                    "camera-strong_goal-camera-strong/reach_goal_d0.json"]


def test_the_robustness_grid_of_the_shipped_models_resumes_and_refuses_a_replaced_bundle(models, tmp_path):
    shipped = tmp_path / "models"
    shutil.copytree(models / "models", shipped)
    env = {**os.environ, "HYPERGOAL_MODELS": str(shipped)}
    out = tmp_path / "robustness"
    args = ["--robustness", "--shipped", "--tasks", "reach", "--difficulties", "d0", "--episodes", "1",
            "--max-steps", "4", "--no-progress"]
    proc = grid(env, out, *args, "--json")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == sorted(ROBUSTNESS_FILES)
    cells = json.loads(proc.stdout)["cells"]
    assert [(c["model"], c["report"], c["status"]) for c in cells] == [
        ("goal", str(out / name), "evaluated") for name in ROBUSTNESS_FILES]
    spellings = [("none", "none"), ("camera:mild", "none"), ("camera", "none"), ("camera:strong", "none"),
                 ("camera", "camera"), ("camera:strong", "camera:strong")]
    digest = sha256_file(shipped / "goal_shipped" / "SHA256SUMS")
    for name, (live, goal) in zip(ROBUSTNESS_FILES, spellings):
        written = report(out / name)
        assert (written["perturb"], written["perturb_goal"], written["variant"]) == (live, goal, "goal")
        assert written["bundle_sha256"] == digest and written["episodes"] == 1

    proc = grid(env, out, *args, "--json")  # nothing left to run
    assert proc.returncode == 0, proc.stderr
    assert [c["status"] for c in json.loads(proc.stdout)["cells"]] == ["kept"] * len(ROBUSTNESS_FILES)

    shutil.rmtree(shipped / "goal_shipped")  # the shipped bundle replaced by another in the same folder
    shutil.copytree(models / "gcbc", shipped / "goal_shipped")
    proc = grid(env, out, "--robustness", "--tasks", "reach", "--models", f"goal={shipped / 'goal_shipped'}",
                "--difficulties", "d0", "--episodes", "1", "--max-steps", "4", "--no-progress")
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        f"error: {out / 'reach_goal_d0.json'} is the report of another bundle than the one at "
        f"{shipped / 'goal_shipped'} now (its SHA256SUMS differs); pass --force to evaluate this one or give "
        f"another --out."]


def test_robustness_is_every_row_not_one_perturbation(models, env, tmp_path):
    proc = grid(env, tmp_path / "r", "--robustness", "--shipped", "--perturb", "camera:strong")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: --robustness runs every row of the robustness table; leave out --perturb and --perturb-goal, or "
        "leave out --robustness to run one perturbation."]
    assert not (tmp_path / "r").exists()
    proc = grid(env, tmp_path / "r", "--robustness", "--shipped", "--tasks", "reach", "sweep")
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        "error: --shipped: models/index.yaml ships no model for sweep; leave sweep out of --tasks or give --models."]
    assert not (tmp_path / "r").exists()
