"""Datasets checked before training, split masks honoured, and what a checkpoint carries for its export.

Every refusal runs the real ``hypergoal-train`` entry point on a real HDF5 file with one thing wrong and asserts
the exact sentence, exit code 1, no optimiser step (a global optimiser step hook counts them) and no checkpoint.
"""

import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from torch.optim.optimizer import register_optimizer_step_pre_hook

from hypergoal.errors import HypergoalError
from hypergoal.export.bundle import export_bundle
from hypergoal.export.heldout import load_held_out
from hypergoal.manifest import read_manifest
from hypergoal.runtime.sessions import open_session
from hypergoal.training.checkpoint import load_checkpoint, unpack_held_out
from hypergoal.training.cli import main as train_main
from hypergoal.training.config import TrainConfig
from hypergoal.training.data import HELD_OUT_FRAMES, DataConfig, DemoStore
from hypergoal.training.goal_threshold import calibrate
from tests.export_fixtures import make_checkpoint
from tests.train_fixtures import write_config, write_demos

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "models" / "pick_place_d0_full.pt"
FRAMES = 20
QUIET = dict(log=lambda *_: None)


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    return write_config(tmp_path_factory.mktemp("cfg") / "tiny.yaml")


def demo_file(path: Path, *, demos: int = 8, image_px: int = 64, masks: dict | None = None) -> Path:
    """The training fixture's demos, with ``rewards`` (the task done over the last 30 % of each demo) and,
    when given, split masks {split: [demo names]}."""
    write_demos(path, demos=demos, frames=FRAMES, image_px=image_px)
    with h5py.File(path, "r+") as f:
        for d in range(demos):
            f[f"data/demo_{d}"].create_dataset("rewards", data=(np.arange(FRAMES) >= 0.7 * FRAMES).astype(np.float32))
        for split, names in (masks or {}).items():
            f.create_dataset(f"mask/{split}", data=np.array(names, dtype="S"))
    return path


def replace(path: Path, key: str, value, demo: int = 3) -> None:
    with h5py.File(path, "r+") as f:
        del f[f"data/demo_{demo}/{key}"]
        f[f"data/demo_{demo}"].create_dataset(key, data=value)


def train(tmp_path: Path, config: Path, *data: Path, extra: tuple = ()) -> tuple[int, dict, int]:
    """Run hypergoal-train --json in this process: (exit code, its JSON document, optimiser steps taken)."""
    steps = []
    handle = register_optimizer_step_pre_hook(lambda *_: steps.append(1))
    out = tmp_path / "run" / "model.pt"
    argv = ["--data", *map(str, data), "--out", str(out), "--config", str(config), "--max-steps", "2", "--json",
            *extra]
    stdout = io.StringIO()
    try:
        with contextlib.redirect_stdout(stdout):
            code = train_main(argv)
    finally:
        handle.remove()
    return code, json.loads(stdout.getvalue()), len(steps)


def assert_refused(tmp_path: Path, config: Path, expected: str, *data: Path) -> None:
    code, document, steps = train(tmp_path, config, *data)
    assert (code, steps) == (1, 0), document
    assert document == {"result": "error", "error": expected, "exit_code": 1}
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").iterdir())


def label(path: Path, demo: int = 3) -> str:
    return f"{path.resolve()}:demo_{demo}"


# -- refusals, one test each ------------------------------------------------------------------------------------------

def test_seven_wide_actions_are_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    replace(path, "actions", np.zeros((FRAMES, 7), np.float32))
    assert_refused(tmp_path, config, f"the actions of demo {label(path)} have shape (20, 7) but the panda arm takes 8 "
                   f"values a frame (7 joint targets [rad] + 1 gripper command); record absolute joint targets and "
                   f"the gripper command as docs/dataset.md describes.", path)


def test_84_px_images_are_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5", image_px=84)
    assert_refused(tmp_path, config, f"the images of demo {label(path, 0)} are 84x84 px, which the exported encoder "
                   f"cannot bring to image_size_px 32 by whole block means (it needs a square whose side is a "
                   f"multiple of 32); set data.image_size_px to a divisor of 84 (42, 28, 21, 14, 12) or data.crop_px "
                   f"to a square whose side is a multiple of 32.", path)


def test_two_wide_gripper_is_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    replace(path, "obs/gripper", np.full((FRAMES, 2), 0.04, np.float32))
    assert_refused(tmp_path, config, f"obs 'gripper' of demo {label(path)} has shape (20, 2) but the gripper is one "
                   f"opening value a frame, (T, 1) in [0, 1] (1 = open); convert it (two finger positions [m]: the gap "
                   f"between the fingers / 0.08 m) or set data.gripper_key to such a key.", path)


def test_joint_positions_of_another_arm_are_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    replace(path, "obs/joint_pos", np.zeros((FRAMES, 6), np.float32))
    assert_refused(tmp_path, config, f"obs 'joint_pos' of demo {label(path)} has shape (20, 6) but the panda arm has "
                   f"7 joints; set data.joint_key to the key holding its 7 joint positions [rad].", path)


def test_float_images_are_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    replace(path, "obs/agentview_image", np.zeros((FRAMES, 64, 64, 3), np.float32))
    assert_refused(tmp_path, config, f"obs 'agentview_image' of demo {label(path)} is float32 (20, 64, 64, 3), not "
                   f"(T, H, W, 3) uint8; set image_key to an RGB camera key.", path)


def test_a_nan_joint_position_is_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    with h5py.File(path, "r+") as f:
        f["data/demo_3/obs/joint_pos"][5, 2] = np.nan
    assert_refused(tmp_path, config, f"demo {label(path)} has non-finite obs 'joint_pos' (NaN or inf) at frame 5; "
                   f"drop that demo or collect it again.", path)


def test_a_gripper_command_outside_zero_to_one_is_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    with h5py.File(path, "r+") as f:
        actions = f["data/demo_3/actions"]
        actions[:, 7] = np.where(np.arange(FRAMES) >= 10, -1.0, 1.0)  # the -1/1 gripper of robosuite's actions
    assert_refused(tmp_path, config, f"the gripper command (the actions' last column) of demo {label(path)} is -1 at "
                   f"frame 10, outside the opening fractions [0, 1] (1 = open) the panda arm takes; rescale it as "
                   f"docs/dataset.md describes.", path)


def test_two_camera_sizes_are_refused_before_training(tmp_path, config):
    first = demo_file(tmp_path / "a.hdf5")
    second = demo_file(tmp_path / "b.hdf5", image_px=128)
    assert_refused(tmp_path, config, f"the images of demo {label(second, 0)} are 128x128 px but those of demo "
                   f"{label(first, 0)} are 64x64 px; the exported encoder takes one camera size, so train on files "
                   f"recorded with the same camera.", first, second)


def test_a_mask_naming_a_missing_demo_is_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5", masks={"train": ["demo_0", "demo_1"], "valid": ["demo_42"]})
    assert_refused(tmp_path, config, f"mask/valid of {path.resolve()} names demo_42, which the file does not hold; fix "
                   f"the mask or collect the file again.", path)


def test_masks_sharing_a_demo_are_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5", masks={"train": ["demo_0", "demo_1"], "valid": ["demo_1"]})
    assert_refused(tmp_path, config, f"mask/train and mask/valid of {path.resolve()} both list demo_1; a demo belongs "
                   f"to one split, fix the masks.", path)


def test_a_mask_that_is_not_a_list_of_names_is_refused_before_training(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    with h5py.File(path, "r+") as f:
        f.create_dataset("mask/valid", data=np.array([4, 5]))
    assert_refused(tmp_path, config, f"mask/valid of {path.resolve()} is int64 (2,), not a list of demo names; write "
                   f"it as byte strings such as b'demo_0' (as robomimic does) or delete it.", path)


def test_the_cli_refusal_is_one_line_and_exit_1(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5")
    replace(path, "actions", np.zeros((FRAMES, 7), np.float32))
    proc = subprocess.run([sys.executable, "-m", "hypergoal.training.cli", "--data", str(path), "--out",
                           str(tmp_path / "run" / "model.pt"), "--config", str(config)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.splitlines() == [f"error: the actions of demo {label(path)} have shape (20, 7) but the panda "
                                        f"arm takes 8 values a frame (7 joint targets [rad] + 1 gripper command); "
                                        f"record absolute joint targets and the gripper command as docs/dataset.md "
                                        f"describes."]
    assert not (tmp_path / "run").exists()


# -- split masks ------------------------------------------------------------------------------------------------------

def test_masks_decide_the_split_and_other_files_are_drawn(tmp_path):
    masked = demo_file(tmp_path / "m.hdf5", demos=6, masks={"train": ["demo_0", "demo_2", "demo_3", "demo_4"],
                                                            "valid": ["demo_1"]})
    plain = demo_file(tmp_path / "p.hdf5", demos=4)
    cfg = DataConfig(image_size_px=16, valid_fraction=0.25)
    store = DemoStore.load([masked, plain], cfg)
    names = [n.rpartition("/")[2] for n in store.demo_names]
    assert names[:5] == [f"m.hdf5:demo_{k}" for k in (0, 1, 2, 3, 4)]  # demo_5 is in neither mask: left out
    assert store.is_valid[:5].tolist() == [False, True, False, False, False]
    assert store.is_valid[5:].sum() == 1 and store.num_demos == 9  # 0.25 of the 4 unmasked demos
    only_valid = demo_file(tmp_path / "v.hdf5", demos=4, masks={"valid": ["demo_2"]})
    assert DemoStore.load([only_valid], cfg).is_valid.tolist() == [False, False, True, False]
    drawn = DemoStore.load([masked], DataConfig(image_size_px=16, valid_fraction=0.5, split_from_masks=False))
    assert drawn.num_demos == 6 and drawn.is_valid.sum() == 3


def test_training_validates_on_the_masked_demos(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5", masks={"train": [f"demo_{k}" for k in range(8) if k not in (2, 6)],
                                                 "valid": ["demo_2", "demo_6"]})
    code, summary, steps = train(tmp_path, config, path)
    assert code == 0 and steps == 4  # two stages of --max-steps 2
    ckpt = load_checkpoint(tmp_path / "run" / "model.pt")
    assert ckpt["data_summary"]["valid_demo_names"] == [label(path, 2), label(path, 6)]
    assert summary["data"]["valid_demos"] == 2 and summary["data"]["train_demos"] == 6


# -- what the checkpoint carries --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def relative_run(tmp_path_factory, config):
    """Trained from its own folder with a relative --data path; returns (folder, checkpoint, demo file)."""
    folder = tmp_path_factory.mktemp("relative")
    with h5py.File(demo_file(folder / "demos.hdf5"), "r+") as f:
        f["data"].attrs["env_args"] = json.dumps({"env_kwargs": {"task": "pick_place", "control_hz": 12.5}})
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        code, _, _ = train(folder, config, Path("demos.hdf5"))
    finally:
        os.chdir(cwd)
    assert code == 0
    return folder, folder / "run" / "model.pt", folder / "demos.hdf5"


def test_the_checkpoint_names_its_files_by_absolute_path(relative_run):
    folder, ckpt_path, demos = relative_run
    summary = load_checkpoint(ckpt_path)["data_summary"]
    assert summary["files"] == [str(demos.resolve())]
    assert all(name.startswith(f"{demos.resolve()}:demo_") for name in summary["valid_demo_names"])


def test_the_checkpoint_carries_source_frames_and_the_calibration(relative_run):
    _, ckpt_path, demos = relative_run
    ckpt = load_checkpoint(ckpt_path)
    carried = [unpack_held_out(raw) for raw in ckpt["held_out_frames"]]
    assert [name for name, _, _ in carried] == ckpt["data_summary"]["valid_demo_names"]  # 2 valid demos
    frames = np.unique(np.linspace(0, FRAMES - 1, HELD_OUT_FRAMES).round().astype(int))
    with h5py.File(demos) as f:
        for name, images, proprio in carried:
            obs = f["data"][name.rpartition(":")[2]]["obs"]
            np.testing.assert_array_equal(images, obs["agentview_image"][()][frames])  # 64 px, as stored
            np.testing.assert_array_equal(proprio[:, :7], obs["joint_pos"][()][frames])
    # the same calibration, computed independently: the exported encoder graph on the demos read from the file
    cal = ckpt["goal_calibration"]
    bundle = ckpt_path.parent / "bundle"
    export_bundle(ckpt_path, bundle, **QUIET)
    encoder = open_session(bundle / "encoder.onnx")
    cfg = TrainConfig.from_dict(ckpt["config"]).data
    again = calibrate(lambda im: encoder.run(None, {"image": im})[0], load_held_out(ckpt["data_summary"], cfg, 60),
                      joints=7)
    assert cal["demos"] == again["demos"] == 2 and cal["positives"] == again["positives"] > 0
    assert cal["epsilon"] == pytest.approx(again["epsilon"], rel=1e-3)
    assert cal["negatives"] == again["negatives"] == 2 * FRAMES * 0.7  # the frames before the task is done


def test_export_without_the_training_data_uses_what_the_checkpoint_carries(relative_run, tmp_path):
    folder, ckpt_path, demos = relative_run
    hidden = demos.with_name("elsewhere.hdf5")
    demos.rename(hidden)
    logs = []
    try:
        result = export_bundle(ckpt_path, tmp_path / "bundle", log=logs.append)
    finally:
        hidden.rename(demos)
    ckpt = load_checkpoint(ckpt_path)
    manifest = read_manifest(tmp_path / "bundle").raw
    goal = manifest["goal"]
    assert goal["epsilon"] == ckpt["goal_calibration"]["epsilon"] and goal["epsilon_source"] == "held-out demos"
    assert manifest["control"]["rate_hz"] == 12.5 and manifest["training"]["tasks"] == ["pick_place"]
    assert result.parity["samples"] == "64 frames of 2 held-out demos"
    assert result.parity["fp32"]["action_norm_max_abs"] < 1e-4
    assert any("held-out frames model.pt carries (16 frames of 2 validation demos" in line for line in logs), logs


def test_resume_refuses_another_validation_split(tmp_path, config):
    path = demo_file(tmp_path / "d.hdf5", masks={"train": [f"demo_{k}" for k in range(7)], "valid": ["demo_7"]})
    assert train(tmp_path, config, path)[0] == 0
    with h5py.File(path, "r+") as f:
        del f["mask"]
    code, document, steps = train(tmp_path, config, path, extra=("--resume",))
    assert (code, steps) == (1, 0)
    assert document["error"] == (f"--resume: {tmp_path / 'run' / 'model.pt'} was started on another validation split "
                                 f"(1 valid demos, now 2); resume with the same --data files and data settings "
                                 f"(data.split_from_masks: false gives the valid_fraction split that runs started "
                                 f"before split masks were honoured used).")


def test_a_run_from_before_split_masks_resumes_on_its_own_split(tmp_path):
    """A checkpoint whose config has no split_from_masks was split by valid_fraction: it resumes with
    split_from_masks false, and the default (masks) is refused by the split check, not by the config check."""
    path = demo_file(tmp_path / "d.hdf5", masks={"train": [f"demo_{k}" for k in range(7)], "valid": ["demo_7"]})
    drawn = write_config(tmp_path / "drawn.yaml", data={"split_from_masks": False})
    assert train(tmp_path, drawn, path)[0] == 0
    ckpt_path = tmp_path / "run" / "model.pt"
    ckpt = torch.load(ckpt_path, weights_only=True)
    del ckpt["config"]["data"]["split_from_masks"]
    torch.save(ckpt, ckpt_path)
    code, document, steps = train(tmp_path, write_config(tmp_path / "masks.yaml"), path, extra=("--resume",))
    assert (code, steps) == (1, 0) and "was started on another validation split (2 valid demos, now 1)" in \
        document["error"]
    assert train(tmp_path, drawn, path, extra=("--resume",))[0] == 0


# -- a checkpoint from before checkpoints carried these ---------------------------------------------------------------

def test_the_shipped_old_checkpoint_away_from_its_data_is_refused_with_the_fix(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hypergoal.export.cli", str(SHIPPED), "--out", "bundle"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and not (tmp_path / "bundle").exists()
    assert proc.stderr.splitlines() == [
        f"error: {SHIPPED} carries no goal threshold (it was written before checkpoints carried one) and its "
        f"validation demos (data/pick_place_d0.hdf5) are not readable here; export it from the folder it was trained "
        f"in or next to those files, or pass --epsilon E (bench/epsilon_closed_loop.py picks one from rollouts in the "
        f"simulator)."]


def test_the_shipped_old_checkpoint_exports_with_epsilon_and_warns_of_random_parity(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hypergoal.export.cli", str(SHIPPED), "--out", "bundle",
                           "--epsilon", "1.5"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert f"warning: the parity check runs on random inputs: {SHIPPED} carries no held-out frames" in proc.stdout
    goal = read_manifest(tmp_path / "bundle").raw["goal"]
    assert goal["epsilon"] == 1.5 and goal["epsilon_source"] == "--epsilon"


def test_a_run_without_validation_demos_exports_only_with_epsilon(tmp_path):
    config = write_config(tmp_path / "novalid.yaml", data={"valid_fraction": 0.0})
    path = demo_file(tmp_path / "d.hdf5")
    assert train(tmp_path, config, path)[0] == 0
    ckpt = tmp_path / "run" / "model.pt"
    assert load_checkpoint(ckpt)["goal_calibration"] is None and load_checkpoint(ckpt)["held_out_frames"] == []
    with pytest.raises(HypergoalError, match="carries no goal threshold because its training had no validation"):
        export_bundle(ckpt, tmp_path / "bundle", **QUIET)


def test_an_old_checkpoint_next_to_its_demos_is_calibrated_there_as_training_would(tmp_path):
    demos = demo_file(tmp_path / "d.hdf5")
    carried = make_checkpoint(tmp_path / "new.pt", "goal", demos, seed=4)
    old = make_checkpoint(tmp_path / "old.pt", "goal", demos, seed=4, carry=False)  # the same weights
    logs = []
    export_bundle(old, tmp_path / "old", log=logs.append)
    goal = read_manifest(tmp_path / "old").raw["goal"]
    assert goal["epsilon_source"] == "held-out demos" and goal["calibration"]["demos"] == 2
    assert goal["epsilon"] == pytest.approx(load_checkpoint(carried)["goal_calibration"]["epsilon"], rel=1e-3)
    assert any("(calibrated here from their files)" in line for line in logs), logs


def test_masks_that_leave_every_demo_out_are_refused(tmp_path):
    path = demo_file(tmp_path / "d.hdf5", masks={"train": [], "valid": []})
    with pytest.raises(HypergoalError) as err:
        DemoStore.load([path], DataConfig(image_size_px=16))
    assert str(err.value) == ("the files' split masks leave every demo out (none is in mask/train or mask/valid); "
                              "fix the masks or set data.split_from_masks to false.")


def test_a_checkpoint_with_a_two_wide_gripper_is_refused_by_the_export(tmp_path):
    """What hypergoal-train now refuses, a checkpoint trained elsewhere may still hold: 9 proprio values."""
    demos = demo_file(tmp_path / "d.hdf5")
    with h5py.File(demos, "r+") as f:
        for d in range(8):
            del f[f"data/demo_{d}/obs/gripper"]
            f[f"data/demo_{d}"].create_dataset("obs/gripper", data=np.full((FRAMES, 2), 0.5, np.float32))
    ckpt = make_checkpoint(tmp_path / "m.pt", "gcbc", demos)
    with pytest.raises(HypergoalError) as err:
        export_bundle(ckpt, tmp_path / "b", **QUIET)
    assert str(err.value) == ("the model reads 9 proprioception values but the panda arm reports 7 joint positions + "
                              "1 gripper opening; retrain it on data of that arm.")
    assert not (tmp_path / "b").exists()
