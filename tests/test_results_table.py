"""bench/robustness_table.py and bench/results_table.py on reports: hand-written ones whose Wilson intervals are
worked out by hand below, the committed ones in docs/results/, and those a real hypergoal-grid --robustness writes.
The shipped models are the repository's real bundles, listed in a models/index.yaml of the test's own."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hypergoal.digests import sha256_file

ROOT = Path(__file__).resolve().parents[1]
#: the shipped models of these tests: real bundles of the repository, by absolute path
SHIPPED = {"pick_place": {"gcbc": ROOT / "models" / "pick_place_gcbc", "full": ROOT / "models" / "pick_place_full"},
           "drawer": {"gcbc": ROOT / "models" / "drawer_gcbc"}}
ROWS = ["clean", "mild", "standard", "strong", "standard, goal photo perturbed", "strong, goal photo perturbed"]


@pytest.fixture
def env(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    (models / "index.yaml").write_text(yaml.safe_dump(
        {task: {v: str(folder) for v, folder in variants.items()} for task, variants in SHIPPED.items()}))
    return {**os.environ, "HYPERGOAL_MODELS": str(models)}


def digest(task, variant):
    return sha256_file(SHIPPED[task][variant] / "SHA256SUMS")


def write_report(path, task, variant, difficulty, perturb, perturb_goal, outcomes, *, first_seed=10000,
                 sha=None):
    """A report as hypergoal-grid writes one, its rollouts given as (env_success, auto_success) pairs."""
    rollouts = [{"seed": first_seed + k, "env_success": e, "auto_success": a} for k, (e, a) in enumerate(outcomes)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"task": task, "variant": variant, "difficulty": difficulty, "first_seed": first_seed,
                                "perturb": perturb, "perturb_goal": perturb_goal, "episodes": len(rollouts),
                                "bundle_sha256": sha or digest(task, variant), "rollouts": rollouts}))


def outcomes(detected, missed, false_alarm, failed):
    """Rollouts: successes detected, successes missed, failures called done, failures seen as such."""
    return ([(True, True)] * detected + [(True, False)] * missed + [(False, True)] * false_alarm +
            [(False, False)] * failed)


def table(env, root):
    proc = subprocess.run([sys.executable, "bench/robustness_table.py", "--root", str(root)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.splitlines()


def line(lines, *cells):
    head = "| " + " | ".join(cells) + " |"
    found = [ln for ln in lines if ln.startswith(head)]
    assert len(found) == 1, (head, lines)
    return found[0]


def test_cells_carry_wilson_intervals_and_each_bar_is_met_or_not(env, tmp_path):
    root = tmp_path / "robustness"
    write_report(root / "camera" / "pick_place_gcbc_d0.json", "pick_place", "gcbc", "d0", "camera", "none",
                 outcomes(46, 2, 1, 1))  # success 48/50, detection right 47/50, recall 46/48
    write_report(root / "camera" / "pick_place_gcbc_d2.json", "pick_place", "gcbc", "d2", "camera", "none",
                 outcomes(45, 0, 0, 5))  # 45/50, 50/50, 45/45
    write_report(root / "camera-strong" / "pick_place_gcbc_d0.json", "pick_place", "gcbc", "d0", "camera:strong",
                 "none", outcomes(40, 0, 0, 10))  # 40/50, 50/50, 40/40
    write_report(root / "pick_place_gcbc_d0.json", "pick_place", "gcbc", "d0", "none", "none", outcomes(2, 0, 0, 0),
                 first_seed=500)  # a smoke of 2 rollouts on other seeds
    write_report(root / "camera-mild" / "pick_place_gcbc_d0.json", "pick_place", "gcbc", "d0", "camera:mild",
                 "none", outcomes(50, 0, 0, 0), sha="0" * 64)  # of a bundle since replaced
    write_report(root / "camera" / "pick_place_gcbcaug_d0.json", "pick_place", "gcbc", "d0", "camera", "none",
                 outcomes(50, 0, 0, 0), sha=digest("pick_place", "gcbc"))  # not a shipped model's name
    lines = table(env, root)
    # Wilson 95 %, z = 1.96: 48/50 -> centre (0.96 + z^2/100) / (1 + z^2/50) = 0.927, half-width 0.062;
    # 47/50 -> 0.909 +- 0.071; 46/48 -> 0.924 +- 0.064; 45/50 -> 0.871 +- 0.085; 50/50 -> 0.964 +- 0.036;
    # 45/45 -> 0.961 +- 0.039; 40/50 -> 0.779 +- 0.109; 40/40 -> 0.956 +- 0.044; 2/2 -> 0.671 +- 0.329
    assert line(lines, "pick_place", "gcbc", "standard") == (
        "| pick_place | gcbc | standard | 0.96 [0.87, 0.99] | 0.94 [0.84, 0.98] | 0.96 [0.86, 0.99] | "
        "0.90 [0.79, 0.96] | 1.00 [0.93, 1.00] | 1.00 [0.92, 1.00] |")
    assert line(lines, "pick_place", "gcbc", "strong") == (
        "| pick_place | gcbc | strong | 0.80 [0.67, 0.89] | 1.00 [0.93, 1.00] | 1.00 [0.91, 1.00] | – | – | – |")
    smoke = "1.00 [0.34, 1.00] (n 2, seed 500)"
    assert line(lines, "pick_place", "gcbc", "clean") == \
        f"| pick_place | gcbc | clean | {smoke} | {smoke} | {smoke} | – | – | – |"
    assert line(lines, "pick_place", "gcbc", "mild") == "| pick_place | gcbc | mild | – | – | – | – | – | – |"
    for task, variant in (("pick_place", "full"), ("drawer", "gcbc")):
        for row in ROWS:  # every shipped model has every row, not run
            assert line(lines, task, variant, row) == f"| {task} | {variant} | {row} | – | – | – | – | – | – |"
    assert not [ln for ln in lines if "gcbcaug" in ln]
    bars = lines.index("") + 1
    assert lines[bars] == ("| task | model | standard d0 ≥ 0.95 | standard d2 ≥ 0.85 | strong d0 ≥ 0.85 | "
                           "detection, standard ≥ 0.95 | detection, standard, goal photo ≥ 0.95 | "
                           "detection, strong ≥ 0.85 | detection, strong, goal photo ≥ 0.85 |")
    assert line(lines[bars:], "pick_place", "gcbc") == (
        "| pick_place | gcbc | met (0.96) | met (0.90) | **not met** (0.80) | **not met** (0.94) | – | "
        "– (d2 not run) | – |")
    assert line(lines[bars:], "drawer", "gcbc") == "| drawer | gcbc | – | – | – | – | – | – | – |"
    assert lines[-2:] == ["Left out (their cells show –):",
                          f"- {root / 'camera-mild' / 'pick_place_gcbc_d0.json'} is of another bundle than the one "
                          f"shipped now"]


def test_committed_reports_that_do_not_name_their_bundle_fill_no_cell(env):
    """docs/results/camera/pick_place_full_d0.json is a standard-level d0 report of models/pick_place_full, written
    before reports recorded the bundle's digest: which bundle it was cannot be told, so it is listed, not used."""
    lines = table(env, ROOT / "docs" / "results" / "camera")
    assert line(lines, "pick_place", "full", "standard") == "| pick_place | full | standard | – | – | – | – | – | – |"
    assert f"- {ROOT}/docs/results/camera/pick_place_full_d0.json does not say which bundle it was (no " \
           f"bundle_sha256)" in lines


def test_the_robustness_grid_writes_what_the_table_reads(env, tmp_path):
    out = tmp_path / "robustness"
    proc = subprocess.run([sys.executable, "-m", "hypergoal.evaluation.grid", "--robustness", "--shipped", "--tasks",
                           "drawer", "--difficulties", "d0", "--episodes", "1", "--max-steps", "4", "--out",
                           str(out), "--no-progress"], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env=env)
    assert proc.returncode == 0, proc.stderr
    lines = table(env, out)
    # 4 ticks: no success, none detected -> success 0/1 (Wilson 0.00-0.79), detection right 1/1 (0.21-1.00)
    for row in ROWS:
        assert line(lines, "drawer", "gcbc", row) == (
            f"| drawer | gcbc | {row} | 0.00 [0.00, 0.79] (n 1) | 1.00 [0.21, 1.00] (n 1) | – (no success) (n 1) | "
            f"– | – | – |")
    assert line(lines[lines.index(""):], "drawer", "gcbc") == (
        "| drawer | gcbc | **not met** (0.00, n 1) | – | **not met** (0.00, n 1) | – (d2 not run) | – (d2 not run) | "
        "– (d2 not run) | – (d2 not run) |")
    assert "Left out" not in "\n".join(lines)


def test_the_results_table_leaves_the_robustness_reports_out(tmp_path):
    root = tmp_path / "results"
    root.mkdir()
    shutil.copy(ROOT / "docs" / "results" / "pick_place_gcbc_d0.json", root)  # 0.98, committed
    write_report(root / "robustness" / "pick_place_gcbc_d0.json", "pick_place", "gcbc", "d0", "none", "none",
                 outcomes(1, 0, 0, 1))  # 0.50, the shipped bundle's: not this table's row
    (root / "tabletop_expert").mkdir()  # another kind of JSON (bench/tabletop_expert_success.py's): no row either
    shutil.copy(ROOT / "docs" / "results" / "tabletop_expert" / "report.json", root / "tabletop_expert")
    proc = subprocess.run([sys.executable, "bench/results_table.py", "--root", str(root)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[2:] == ["| pick_place | GCBC | 0.98 | – | – | 0.98 | 1.00 | 1.00 | 1.00 | 0.76 |"]


def test_a_missing_root_is_one_sentence(env, tmp_path):
    proc = subprocess.run([sys.executable, "bench/robustness_table.py", "--root", str(tmp_path / "none")], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"error: no folder {tmp_path / 'none'}; give the --out of hypergoal-grid "
                                   f"--robustness.")
