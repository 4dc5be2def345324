"""Training configs that extend another (``extends``) and the recipe of each task, which ``hypergoal-train`` picks
for a task's demos when no ``--config`` is given."""

import contextlib
import io
import json

import h5py
import pytest
import torch

from hypergoal.config import config_path
from hypergoal.errors import ConfigError
from hypergoal.sim_bridge.tasks import MANIPULATION_TASKS, TASKS
from hypergoal.training.cli import main as train_main
from hypergoal.training.config import load_train_config, task_recipe
from tests.train_fixtures import write_demos


def test_a_file_that_extends_another_replaces_only_what_it_gives(tmp_path):
    (tmp_path / "base.yaml").write_text("optim: {lr: 0.002, batch_size: 64}\nlosses: {privileged_weights: [1, 2]}\n"
                                        "augment_pad_px: 3\n")
    (tmp_path / "mid.yaml").write_text("extends: base.yaml\noptim: {batch_size: 32}\n")
    (tmp_path / "top.yaml").write_text("extends: mid.yaml\nlosses: {privileged_weights: [7]}\n")
    cfg = load_train_config(tmp_path / "top.yaml")
    assert (cfg.optim.lr, cfg.optim.batch_size) == (0.002, 32)  # a setting merged, its neighbour kept
    assert cfg.losses.privileged_weights == (7.0,)  # a list replaced as a whole
    assert cfg.augment_pad_px == 3 and cfg.extends is None  # resolved: a checkpoint never carries extends


def test_extends_cycles_and_missing_files_are_refused_in_one_sentence(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    with pytest.raises(ConfigError, match=r"extends itself through a\.yaml -> b\.yaml"):
        load_train_config(tmp_path / "a.yaml")
    (tmp_path / "c.yaml").write_text("extends: nowhere.yaml\n")
    with pytest.raises(ConfigError, match="extends nowhere.yaml, which is not in"):
        load_train_config(tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("extends: ../a.yaml\n")
    with pytest.raises(ConfigError, match="extends must match"):
        load_train_config(tmp_path / "d.yaml")


@pytest.mark.parametrize("task", MANIPULATION_TASKS)
def test_every_task_has_the_camera_augmented_recipe_with_one_weight_per_privileged_dimension(task):
    cfg = load_train_config(task_recipe(task))
    assert (cfg.augment_pad_px, cfg.augment_brightness, cfg.augment_pixel_noise_std) == (3, 0.2, 4.0)
    keypoints = len(TASKS[task].keypoint_names)
    weights = cfg.losses.privileged_weights
    assert weights is None or len(weights) == 3 + 3 * keypoints + 1  # hand xyz, each keypoint's xyz, grasp
    assert task_recipe("reach") is None or task == "reach"


def _demos_of(path, task):
    write_demos(path, demos=6, frames=16)
    with h5py.File(path, "a") as f:
        f["data"].attrs["env_args"] = json.dumps({"env_kwargs": {"task": task}})
    return path


def _train(argv):
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = train_main(argv)
    return code, json.loads(stdout.getvalue())


def test_without_config_the_demos_task_recipe_is_used(tmp_path):
    # stack's recipe weighs 10 privileged dimensions; these demos have 7, so the run is refused naming the 10 --
    # which only stack.yaml, not default.yaml (no weights), would ask for
    demos = _demos_of(tmp_path / "stack.hdf5", "stack")
    code, document = _train(["--data", str(demos), "--out", str(tmp_path / "s.pt"), "--max-steps", "1", "--json"])
    assert code == 1 and "privileged_weights has 10 weights" in document["error"]
    # drawer's recipe weighs every dimension alike: it trains, and the checkpoint carries the recipe's settings
    demos = _demos_of(tmp_path / "drawer.hdf5", "drawer")
    out = tmp_path / "d.pt"
    code, _ = _train(["--data", str(demos), "--out", str(out), "--max-steps", "1", "--variant", "gcbc", "--json"])
    assert code == 0
    stored = torch.load(out, weights_only=False)["config"]
    assert stored == load_train_config(config_path("train/drawer.yaml")).with_overrides(variant="gcbc").to_dict()
    assert stored["augment_pad_px"] == 3 and stored["model"]["encoder_keypoint_temperature"] == 10.0
