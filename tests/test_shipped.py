"""The shipped bundles: each one models/index.yaml names verifies, fits the arm, and reaches its example goal."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hypergoal.manifest import read_manifest
from hypergoal.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
INDEX = yaml.safe_load((ROOT / "models" / "index.yaml").read_text())
SHIPPED = [(task, variant, folder) for task, variants in INDEX.items() for variant, folder in variants.items()]
#: shipped bundles known to miss their example goal, and why; strict: one that starts reaching it fails the suite
#: until it is taken off this list
KNOWN_MISSES: dict[tuple[str, str], str] = {}  # (task, variant) -> why its example goal is missed


def _example_cases():
    for task, variant, folder in SHIPPED:
        reason = KNOWN_MISSES.get((task, variant))
        marks = [pytest.mark.xfail(reason=reason, strict=True)] if reason else []
        yield pytest.param(task, variant, folder, marks=marks, id=f"{task}-{variant}")


def test_shipped_bundles_fit_in_40_mb():
    size = sum(p.stat().st_size for p in (ROOT / "models").rglob("*") if p.is_file())
    assert size <= 40e6, f"models/ holds {size / 1e6:.1f} MB"


@pytest.mark.parametrize("task,variant,folder", SHIPPED)
def test_shipped_bundle_verifies_and_matches_the_arm(task, variant, folder):
    manifest = read_manifest(ROOT / "models" / folder)
    assert manifest.variant == variant and task in manifest.raw["training"]["tasks"]
    assert tuple(manifest.raw["robot"]["joint_names"]) == load_robot("panda").joint_names
    assert manifest.epsilon is not None and manifest.raw["goal"]["calibration"]["recall"] >= 0.9


@pytest.mark.parametrize("task,variant,folder", list(_example_cases()))
def test_the_example_goal_is_reached(task, variant, folder):
    """What the README's main command does, on every shipped bundle (as fast as the simulator steps)."""
    goal = ROOT / "examples" / task / "goal.png"
    proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal), "--variant", variant,
                           "--fast", "--json"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["result"] == "goal" and summary["env_success"] is True and summary["variant"] == variant
