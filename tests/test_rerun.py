"""--rerun: runs and rollouts as Rerun recordings, read back with the Rerun SDK's own reader (rerun.chunk.RrdReader).

The recordings come from real runs of a small exported bundle on the in-process MuJoCo arm (the pick_place scene of
examples/); each value read back is compared with what the same run's ``--record`` CSV and frames hold (another
writer of the same ticks).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from hypergoal.export.bundle import export_bundle
from hypergoal.runtime import rerun_log as rl
from hypergoal.runtime.goal import load_goal
from hypergoal.runtime.loop import ControlLoop, LoopConfig
from hypergoal.runtime.policy import Policy
from hypergoal.runtime.recorder import Recorder, read_steps
from hypergoal.runtime.safety import REASONS
from hypergoal.runtime.ticks import TickRing
from hypergoal.sim_bridge.sim_driver import InProcessSimArm
from tests.export_fixtures import make_checkpoint

rr_chunk = pytest.importorskip("rerun.chunk")

ROOT = Path(__file__).resolve().parents[1]
GOAL = ROOT / "examples" / "pick_place" / "goal.png"
ENTITIES = {getattr(rl, name) for name in dir(rl) if name.isupper() and isinstance(getattr(rl, name), str)
            and "/" in getattr(rl, name)}


def read_rrd(path: Path) -> dict[str, dict[str, list]]:
    """entity path (no leading /) -> {"static": [record batches], "tick": [tick values], column: [values]} for every
    recording chunk in the file, concatenated in tick order."""
    reader = rr_chunk.RrdReader(path)
    assert len(reader.recordings()) == 1
    out: dict[str, dict[str, list]] = {}
    for chunk in reader.stream().to_chunks():
        entity = chunk.entity_path.lstrip("/")
        if entity.startswith("__"):
            continue
        entry = out.setdefault(entity, {"static": [], "tick": []})
        batch = chunk.to_record_batch()
        if chunk.is_static:
            entry["static"].append(batch)
            continue
        entry["tick"] += batch.column("tick").to_pylist()
        entry.setdefault("wall_time_ns", []).extend(batch.column("wall_time").cast("int64").to_pylist())
        for name in batch.schema.names:
            if ":" in name:
                entry.setdefault(name, []).extend(batch.column(name).to_pylist())
    for entry in out.values():
        order = np.argsort(entry["tick"], kind="stable")
        for key, values in entry.items():
            if key != "static":
                entry[key] = [values[k] for k in order]
    return out


def image_of(entry: dict, k: int | None = None) -> np.ndarray:
    """Image ``k`` of an entity's rows (None: its static image) as (H, W, 3) uint8."""
    if k is None:
        row = entry["static"][0].to_pydict()
        buffer, fmt = row["Image:buffer"][0], row["Image:format"][0]
    else:
        buffer, fmt = entry["Image:buffer"][k], entry["Image:format"][k]
    (buffer,), (fmt,) = buffer, fmt  # one instance per row
    assert fmt["color_model"] == 2 and fmt["channel_datatype"] == 6  # Rerun's RGB and U8
    return np.asarray(buffer, np.uint8).reshape(fmt["height"], fmt["width"], 3)


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    """A small untrained G-variant bundle for the sim's 128 px frames (goal detection off in effect)."""
    root = tmp_path_factory.mktemp("rerun_bundle")
    ckpt = make_checkpoint(root / "goal.pt", "goal", seed=3)
    return export_bundle(ckpt, root / "bundle", epsilon=1e-6, log=lambda *_: None).out


@pytest.fixture(scope="module")
def run(bundle, tmp_path_factory):
    """hypergoal-run for 30 ticks with --record and --rerun: (summary, folder, wall-clock span [ns])."""
    folder = tmp_path_factory.mktemp("rerun_run")
    before_ns = time.time_ns()
    proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(GOAL), "--bundle",
                           str(bundle), "--max-steps", "30", "--fast", "--record", str(folder / "rec"), "--rerun",
                           str(folder / "run.rrd"), "--json"], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 3, proc.stderr  # a timeout after 30 ticks
    summary = json.loads(proc.stdout)
    return summary, folder, (before_ns, time.time_ns())


def test_every_tick_is_in_the_recording_with_the_values_the_loop_used(run):
    summary, folder, (before_ns, after_ns) = run
    data = read_rrd(folder / "run.rrd")
    assert set(data) >= ENTITIES - {rl.SAFETY_EVENTS} and set(data) <= ENTITIES
    steps = read_steps(folder / "rec")
    n = summary["steps"]
    assert n == 30 and summary["rerun_dropped_ticks"] == 0 and len(steps["step"]) == n
    for entity in (rl.CAMERA, rl.JOINTS_MEASURED, rl.JOINTS_COMMANDED, rl.LATENT_DISTANCE, rl.COMPUTE_MS,
                   rl.SAFETY_CHANGED):
        assert data[entity]["tick"] == list(range(n)), entity
    joint_names = [c.removeprefix("joint_pos_rad_") for c in steps if c.startswith("joint_pos_rad_")]
    measured = np.array(data[rl.JOINTS_MEASURED]["Scalars:scalars"])
    commanded = np.array(data[rl.JOINTS_COMMANDED]["Scalars:scalars"])
    assert measured.shape == (n, 7)
    for j, name in enumerate(joint_names):
        np.testing.assert_allclose(measured[:, j], steps[f"joint_pos_rad_{name}"], rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(commanded[:, j], steps[f"target_rad_{name}"], rtol=1e-7, atol=1e-9)
    series_names = data[rl.JOINTS_MEASURED]["static"][0].to_pydict()["SeriesLines:names"][0]
    assert series_names == joint_names
    distance = np.array(data[rl.LATENT_DISTANCE]["Scalars:scalars"])[:, 0]
    np.testing.assert_allclose(distance, steps["goal_distance"], rtol=1e-7)
    np.testing.assert_allclose(np.array(data[rl.LATENT_EPSILON]["Scalars:scalars"])[:, 0], summary["epsilon"])
    np.testing.assert_allclose(np.array(data[rl.COMPUTE_MS]["Scalars:scalars"])[:, 0], steps["compute_ms"],
                               rtol=1e-7)
    np.testing.assert_allclose(np.array(data[rl.GRIPPER_COMMANDED]["Scalars:scalars"])[:, 0], steps["gripper_cmd"],
                               rtol=1e-7)
    # camera frames: the very bytes the policy saw; the goal: goal.png
    frames = np.fromfile(folder / "rec" / "frames.u8", np.uint8).reshape(n, 128, 128, 3)
    for k in (0, n // 2, n - 1):
        np.testing.assert_array_equal(image_of(data[rl.CAMERA], k), frames[k])
    np.testing.assert_array_equal(image_of(data[rl.GOAL]), cv2.cvtColor(cv2.imread(str(GOAL)), cv2.COLOR_BGR2RGB))
    # wall-clock timeline: inside the run, one control period apart is not promised (--fast), but increasing
    wall = np.array(data[rl.CAMERA]["wall_time_ns"])
    assert np.all(np.diff(wall) > 0) and before_ns < wall[0] and wall[-1] < after_ns
    # the run's config and summary ride along as documents
    config = json.loads(data[rl.RUN_CONFIG]["static"][0].to_pydict()["TextDocument:text"][0][0])
    assert config["bundle"] == summary["bundle"] and config["goal"] == str(GOAL)
    logged = json.loads(data[rl.RUN_SUMMARY]["static"][0].to_pydict()["TextDocument:text"][0][0])
    assert logged["steps"] == n and logged["rerun_ticks_written"] == n


def test_safety_interventions_match_the_filters_counts(bundle, tmp_path):
    """A step limit of a thousandth of the usual: the filter changes (almost) every command of the run."""
    policy = Policy.from_bundle(bundle)
    goal = load_goal(GOAL)
    policy.set_goal(goal.image)
    cfg = LoopConfig.load(policy, max_steps=20)
    cfg = LoopConfig(**{**cfg.__dict__, "max_step_fraction": cfg.max_step_fraction * 1e-3})
    arm = InProcessSimArm("pick_place", "d0", goal.scene["seed"], realtime=False)
    names, started_ns = list(arm.robot.joint_names), time.monotonic_ns()
    sinks = [Recorder(tmp_path / "rec", policy.image_shape, names, cfg.epsilon, cfg.rate_hz),
             rl.RerunLog(tmp_path / "run.rrd", policy.image_shape, names, cfg.epsilon, started_ns=started_ns)]
    with arm:  # connected after the sinks started, as hypergoal-run does: the first observation is fresh
        result = ControlLoop(arm, policy, cfg, sinks=sinks, started_ns=started_ns).run()
    summary = {**result.summary(), "rerun_ticks_dropped": sinks[1].dropped}
    for sink in sinks:
        sink.close(summary)
    folder = tmp_path
    data = read_rrd(folder / "run.rrd")
    assert rl.GOAL not in data and rl.RUN_CONFIG not in data  # neither was given
    changed = np.array(data[rl.SAFETY_CHANGED]["Scalars:scalars"], dtype=int)  # (ticks, reasons) 0/1
    assert changed.shape[1] == len(REASONS)
    assert data[rl.SAFETY_CHANGED]["static"][0].to_pydict()["SeriesLines:names"][0] == list(REASONS)
    for k, reason in enumerate(REASONS):
        assert changed[:, k].sum() == summary["safety"][reason], reason
    assert summary["safety"]["max_step"] >= len(changed) - 1 and summary["rerun_ticks_dropped"] == 0
    events = data.get(rl.SAFETY_EVENTS, {"tick": [], "TextLog:text": []})
    flagged = [t for t in range(len(changed)) if changed[t].any()]
    assert events["tick"] == flagged
    assert [text for (text,) in events["TextLog:text"]] == [", ".join(r for k, r in enumerate(REASONS) if changed[t, k]) for t in flagged]
    flags = read_steps(folder / "rec")["safety_flags"].astype(int)  # the CSV's bit mask, bit k = REASONS[k]
    np.testing.assert_array_equal(changed, (flags[:, None] >> np.arange(len(REASONS))) & 1)


def test_eval_writes_one_recording_per_rollout(bundle, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hypergoal.evaluation.evaluate", "--bundle", str(bundle),
                           "--task", "pick_place",
                           "--difficulty", "d0", "--episodes", "2", "--seed", "10000", "--max-steps", "15",
                           "--out", str(tmp_path / "report.json"), "--rerun", str(tmp_path / "rrd"), "--no-progress",
                           "--json"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "report.json").read_text())
    assert sorted(p.name for p in (tmp_path / "rrd").iterdir()) == ["pick_place_d0_seed10000.rrd",
                                                                    "pick_place_d0_seed10001.rrd"]
    for rollout in report["rollouts"]:
        data = read_rrd(tmp_path / "rrd" / f"pick_place_d0_seed{rollout['seed']}.rrd")
        assert data[rl.CAMERA]["tick"] == list(range(rollout["steps"]))
        np.testing.assert_allclose(data[rl.LATENT_DISTANCE]["Scalars:scalars"][-1][0], rollout["final_distance"],
                                   rtol=1e-6)
        config = json.loads(data[rl.RUN_CONFIG]["static"][0].to_pydict()["TextDocument:text"][0][0])
        assert config["seed"] == rollout["seed"]


def test_the_ring_never_blocks_the_loop_and_counts_what_it_drops():
    release, written = threading.Event(), []
    ring = TickRing(7, (4, 4, 3), lambda tick: (release.wait(), written.append(tick.step)), name="test", slots=4)
    zeros = np.zeros(7)
    for k in range(10):  # the writer is stuck on the first tick: 4 slots, the 6 others dropped, no wait
        ring.record(k, k * 0.05, zeros, 0.0, zeros, 0.0, zeros, 0.0, 1.0, 1.0, 0.0, 0, np.zeros((4, 4, 3), np.uint8))
    assert ring.dropped == 6
    release.set()
    ring.close()
    assert written == [0, 1, 2, 3] and ring.written == 4


def test_docs_list_every_entity_path():
    text = (ROOT / "docs" / "rerun.md").read_text()
    documented = set(re.findall(r"^\| `([a-z_]+/[a-z_]+)` \|", text, flags=re.MULTILINE))
    assert documented == ENTITIES


def test_a_path_that_is_not_rrd_is_refused_before_anything_moves(bundle, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(GOAL), "--bundle", str(bundle),
                           "--max-steps", "5", "--fast", "--rerun", str(tmp_path / "run.txt")], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 1 and proc.stderr.startswith("error: --rerun") and ".rrd" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not (tmp_path / "run.txt").exists()


def test_without_the_sdk_the_message_names_the_extra():
    code = ("import sys; sys.modules['rerun'] = None; from hypergoal.runtime.cli import main; "
            f"sys.exit(main(['--goal', {str(GOAL)!r}, '--rerun', 'x.rrd', '--json']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    document = json.loads(proc.stdout)
    assert document["exit_code"] == 1 and "hypergoal[viz]" in document["error"]
