"""Goal detection under changed light: the calibration scored on perturbed frames, the rule epsilon follows, and the
view consistency term of encoder pretraining.

Real components throughout: the evaluation levels of config/eval/perturbations.yaml (hypergoal.perturbations with
OpenCV), the real Objective and encoder, a real hypergoal-train run on an HDF5 file written by the test.
"""

import contextlib
import io
import json
from dataclasses import replace

import h5py
import numpy as np
import pytest
import torch

from hypergoal.training import losses
from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.training.cli import main as train_main
from hypergoal.training.config import TrainConfig
from hypergoal.training.goal_threshold import (Degradation, HeldOutDemo, _balanced, calibrate, choose_epsilon,
                                               choose_epsilon_served, describe)
from hypergoal.training.objective import Objective
from hypergoal.training.trainer import build_policy
from tests.train_fixtures import TINY_CONFIG, write_config, write_demos

FRAMES = 20
DIMS = {"proprio_dim": 8, "action_dim": 8, "privileged_dim": 7, "image_size_px": 32}


def mean_colour(images: np.ndarray) -> np.ndarray:
    """A fixed encoder: each image's mean R, G, B and the centre of mass of its red pixels (B, 5)."""
    x = images.astype(np.float64)
    red = (x[..., 0] > 128).astype(np.float64) + 1e-6
    cols = (red * np.arange(images.shape[2])).sum((1, 2)) / red.sum((1, 2))
    rows = (red * np.arange(images.shape[1])[:, None]).sum((1, 2)) / red.sum((1, 2))
    return np.concatenate([x.mean((1, 2)), cols[:, None], rows[:, None]], axis=1)


def fixture_demos(tmp_path, count: int = 4) -> list[HeldOutDemo]:
    """The training fixture's demos (a red square that moves with the first joint), the task done and the arm at
    rest over the last 5 frames."""
    path = write_demos(tmp_path / "d.hdf5", demos=count, frames=FRAMES)
    demos = []
    with h5py.File(path) as f:
        for k in range(count):
            obs = f[f"data/demo_{k}/obs"]
            proprio = np.concatenate([obs["joint_pos"][()], obs["gripper"][()]], axis=1)
            images = obs["agentview_image"][()]
            proprio[-5:], images[-5:] = proprio[-1], images[-1]
            demos.append(HeldOutDemo(f"demo_{k}", images, proprio, np.arange(FRAMES) >= 15))
    return demos


# -- the perturbed calibration -----------------------------------------------------------------------------------------

def test_the_calibration_scores_every_level_with_and_without_a_perturbed_goal_photo(tmp_path):
    demos = fixture_demos(tmp_path)
    report = calibrate(mean_colour, demos, joints=7)
    assert set(report["perturbed"]) == {"standard", "standard_goal", "strong", "strong_goal"}
    assert report["serves"] == ["clean", "standard", "standard_goal"]
    for name, figures in report["perturbed"].items():
        assert 0 <= figures["accuracy"] <= 1 and 0 <= figures["recall"] <= 1, name
        assert (figures["positives"], figures["negatives"]) == (report["positives"], report["negatives"]) == (20, 60)
    # the goal frames are the goal image itself when clean; degraded, they move away from it, strong further
    assert report["goal_distance_median"] == 0.0
    standard, strong = report["perturbed"]["standard"], report["perturbed"]["strong"]
    assert 0 < standard["goal_distance_median"] < strong["goal_distance_median"]
    # deterministic: the same figures again, and from a fresh generator of the same demos
    assert calibrate(mean_colour, iter(demos), joints=7) == report
    line = describe(report)
    assert line.startswith(f"clean accuracy {report['accuracy']:.3f}, recall {report['recall']:.3f}; standard ")
    assert "(goal photo strong too: accuracy" in line


def test_without_levels_the_threshold_is_the_clean_one_as_before(tmp_path):
    demos = fixture_demos(tmp_path)
    report = calibrate(mean_colour, demos, joints=7, levels=())
    d = np.concatenate([np.linalg.norm(mean_colour(x.images) - mean_colour(x.images[-1:]), axis=1) for x in demos])
    y = np.tile((np.arange(FRAMES) >= 15).astype(int), len(demos))
    assert report["epsilon"] == choose_epsilon(d, y)["epsilon"] == report["epsilon_clean_only"]
    assert "perturbed" not in report and report["serves"] == ["clean"]
    assert describe(report).endswith("(clean frames only)")


def brighter(offset: int) -> Degradation:
    """Every pixel ``offset`` brighter (no randomness): the latent's mean colour moves by ``offset``."""
    return Degradation("standard", lambda frames, rng: np.clip(frames.astype(int) + offset, 0, 255).astype(np.uint8))


def test_epsilon_serves_the_perturbed_frames_where_the_clean_rule_would_miss_every_goal():
    # one demo of flat grey frames: not done at values 130..160 (distances 30..60 from the goal value 100), done
    # and at rest at 100 (distance 0). Perturbed 20 brighter: the goal frames sit 20 from the clean goal image.
    values = np.array([160, 155, 150, 145, 140, 135, 130, 130, 100, 100, 100, 100])
    images = np.broadcast_to(values[:, None, None, None], (len(values), 2, 2, 3)).astype(np.uint8)
    demo = HeldOutDemo("grey", images, np.zeros((len(values), 8), np.float32), values == 100)
    encode = lambda im: im.reshape(len(im), -1).mean(1, keepdims=True).astype(np.float64)  # noqa: E731
    report = calibrate(encode, [demo], joints=7, levels=[brighter(20)])
    # clean alone: the middle of (0, 30); served with the brighter frames: inside (20, 30), where both are perfect
    assert report["epsilon_clean_only"] == 15.0 and report["epsilon"] == 25.0
    assert report["balanced_accuracy"] == report["perturbed"]["standard"]["balanced_accuracy"] == 1.0
    assert report["perturbed"]["standard_goal"]["recall"] == 1.0  # the goal photo brighter too: 0 apart again
    clean_rule = calibrate(encode, [demo], joints=7, levels=[brighter(20)], serve=("clean",))
    assert clean_rule["epsilon"] == 15.0 and clean_rule["perturbed"]["standard"]["recall"] == 0.0


def test_epsilon_maximises_the_worst_condition_and_stays_below_the_clean_non_goal_median():
    rng = np.random.default_rng(3)
    labels = np.concatenate([np.ones(40), np.zeros(160)]).astype(int)
    conditions = {"clean": (np.concatenate([rng.uniform(0, 1, 40), rng.uniform(2, 5, 160)]), labels),
                  "standard": (np.concatenate([rng.uniform(1.5, 3, 40), rng.uniform(2.5, 6, 160)]), labels)}
    eps = choose_epsilon_served(conditions, ["clean", "standard"], below=3.5)

    def worst(threshold: float) -> float:
        return min(_balanced(np.sort(d[y == 1]), np.sort(d[y == 0]), np.array([threshold]))[0]
                   for d, y in conditions.values())

    grid = np.linspace(0, 3.5, 4001)
    best = max(worst(t) for t in grid)
    assert worst(eps) == pytest.approx(best, abs=1e-9) and eps < 3.5
    assert worst(choose_epsilon(*conditions["clean"])["epsilon"]) < best - 0.2  # the clean rule fails this case
    # the mean of the two would prefer the clean frames' perfect range; the worst of them does not
    mean_rule = grid[np.argmax([np.mean([_balanced(np.sort(d[y == 1]), np.sort(d[y == 0]), np.array([t]))[0]
                                         for d, y in conditions.values()]) for t in grid[::10]]) * 10]
    assert worst(mean_rule) < worst(eps)
    # a bound below every good threshold is honoured
    assert choose_epsilon_served(conditions, ["clean", "standard"], below=1.2) < 1.2


# -- the consistency term ----------------------------------------------------------------------------------------------

def test_the_consistency_term_is_zero_for_identical_views_and_scale_free():
    z = torch.randn(8, 16, generator=torch.Generator().manual_seed(0))
    assert float(losses.consistency_loss(z, z.clone())) == 0.0
    other = z + 0.1 * torch.randn(8, 16, generator=torch.Generator().manual_seed(1))
    value = float(losses.consistency_loss(z, other))
    assert value > 0
    assert float(losses.consistency_loss(3 * z, 3 * other)) == pytest.approx(value, rel=1e-5)  # a ratio
    # by hand: mean squared distance of matching rows over that of the other pairs
    d = ((z[:, None] - other[None]) ** 2).sum(-1)
    assert value == pytest.approx(float(d.diagonal().mean() / d[~torch.eye(8, dtype=bool)].mean()), rel=1e-5)


def make_batch(privileged: bool = True, size: int = 16) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(1)
    batch = {f"image_{k}": torch.randint(0, 256, (size, 32, 32, 3), dtype=torch.uint8, generator=g)
             for k in ("prev", "cur", "next", "goal")}
    batch.update(proprio_prev=torch.randn(size, 8, generator=g), proprio_cur=torch.randn(size, 8, generator=g),
                 actions=torch.randn(size, 2, 8, generator=g))
    if privileged:
        batch["privileged"] = torch.randn(size, 7, generator=g)
    return batch


def objective(weight: float) -> Objective:
    torch.manual_seed(0)
    cfg = TrainConfig.from_dict(TINY_CONFIG)
    policy = build_policy(cfg, DIMS)
    return Objective(policy, replace(cfg.losses, consistency_weight=weight), (torch.zeros(7), torch.ones(7)),
                     pad_px=3, brightness=0.2, pixel_noise_std=4.0)


def test_weight_zero_leaves_the_pretraining_loss_bit_for_bit_as_without_the_term():
    obj, batch = objective(0.0).train(), make_batch()
    torch.manual_seed(5)
    terms = obj(batch, "pretrain")
    # the loss as the objective computed it before the term existed: one encoder call on current, next and goal
    torch.manual_seed(5)
    n = 4  # shaping_fraction 0.25 of 16
    z = obj._encode(torch.cat([batch["image_cur"], batch["image_next"][:n], batch["image_goal"][:n]]))
    cur, nxt, goal = z.split([16, n, n])
    p, c = obj.policy, obj.cfg
    pred = losses.prediction_loss(p.predict_next(cur[:n], batch["actions"][:n, 0]), nxt)
    dist = losses.distance_hinge_loss(cur[:n], nxt, goal, c.dist_margin)
    privileged = losses.privileged_loss(p.privileged_head(cur), batch["privileged"], obj.privileged_mean,
                                        obj.privileged_scale, obj.privileged_weights)
    total = c.lambda_pred * pred + c.lambda_dist * dist + c.lambda_privileged * privileged
    assert set(terms) == {"pred", "dist", "privileged", "total"}
    assert torch.equal(terms["total"], total)


def test_a_positive_weight_adds_the_term_on_a_second_augmented_view_in_pretraining_only():
    batch = make_batch()
    on = objective(0.5).train()
    torch.manual_seed(5)
    terms = on(batch, "pretrain")
    assert float(terms["consistency"].detach()) > 0  # two independent augmentations of the same frames differ
    c = on.cfg
    base = c.lambda_pred * terms["pred"] + c.lambda_dist * terms["dist"] + c.lambda_privileged * terms["privileged"]
    assert float(terms["total"]) == pytest.approx(float(base + 0.5 * terms["consistency"]), rel=1e-6)
    assert "consistency" not in on.eval()(batch, "pretrain")  # no augmentation, no second view
    assert "consistency" not in on.train()(make_batch(privileged=False), "finetune")
    assert float(on(make_batch(privileged=False), "pretrain")["consistency"]) > 0  # the self-supervised path too
    terms["total"].backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in on.policy.encoder.parameters())


def test_old_configs_read_the_weight_as_zero():
    assert TrainConfig.from_dict(TINY_CONFIG).losses.consistency_weight == 0.0
    assert TrainConfig.from_dict({"losses": {"consistency_weight": 0.3}}).losses.consistency_weight == 0.3


# -- a real training run -----------------------------------------------------------------------------------------------

def test_a_training_run_with_the_term_carries_the_perturbed_calibration(tmp_path):
    path = write_demos(tmp_path / "d.hdf5", demos=8, frames=FRAMES)
    with h5py.File(path, "r+") as f:
        for d in range(8):
            f[f"data/demo_{d}"].create_dataset("rewards", data=(np.arange(FRAMES) >= 14).astype(np.float32))
    config = write_config(tmp_path / "c.yaml", losses={"consistency_weight": 0.5}, augment_brightness=0.2,
                          augment_pixel_noise_std=4)
    out = tmp_path / "run" / "model.pt"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = train_main(["--data", str(path), "--out", str(out), "--config", str(config), "--max-steps", "3",
                           "--json"])
    assert code == 0
    ckpt = load_checkpoint(out)
    pretrain = [h for h in ckpt["history"] if h["stage"] == "pretrain"]
    assert pretrain and pretrain[0]["train"]["consistency"] > 0
    cal = ckpt["goal_calibration"]
    assert cal["demos"] == 2 and set(cal["perturbed"]) == {"standard", "standard_goal", "strong", "strong_goal"}
    assert cal["epsilon"] < cal["non_goal_distance_median"] and cal["epsilon_clean_only"] > 0
    assert json.loads(stdout.getvalue().splitlines()[-1])["goal_calibration"] == cal
