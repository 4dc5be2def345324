"""The learning modules: theta layout, generated layers, shaping losses, variants, against independent references."""

import numpy as np
import pytest
import torch
from torch import nn

from hypergoal.theta import ThetaLayout, mlp_forward
from hypergoal.training import losses
from hypergoal.training.models.config import ModelConfig
from hypergoal.training.models.policy import GoalPolicy, count_parameters
from hypergoal.training.modules.hypernet import HyperZeroHeads, HyPoGen
from hypergoal.training.modules.mlp import target_mlp

SMALL = dict(latent_dim=16, policy_hidden=(32, 32), cond_dim=24, blocks=3, width=16, gcbc_hidden=(64, 64),
             hyperzero_width=32, dynamics_hidden=32, encoder_channels=8, encoder_keypoints=8)


def make_policy(variant: str, **kw) -> GoalPolicy:
    torch.manual_seed(0)
    return GoalPolicy(ModelConfig(variant=variant, **{**SMALL, **kw}), proprio_dim=8, action_dim=8, chunk=2,
                      privileged_dim=5)


def latents(b=4, d=16, seed=1):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(b, d, generator=g) for _ in range(3)] + [torch.randn(b, 8, generator=g) for _ in range(2)]


def test_theta_has_exactly_the_target_mlps_parameter_count():
    layout = ThetaLayout((40, 32, 32, 16))
    reference = nn.Sequential(nn.Linear(40, 32), nn.SiLU(), nn.Linear(32, 32), nn.SiLU(), nn.Linear(32, 16))
    assert layout.size == count_parameters(reference)
    theta = HyPoGen(layout, 12, blocks=2, width=8)(torch.randn(3, 12)).dense()
    assert theta.shape == (3, layout.size)


def test_target_mlp_matches_numpy_reference_and_has_no_last_activation():
    layout = ThetaLayout((6, 5, 4, 3))
    rng = np.random.default_rng(0)
    theta = rng.normal(size=(2, layout.size))
    x = rng.normal(size=(2, 6))
    got = target_mlp(torch.tensor(theta), layout, torch.tensor(x)).numpy()
    np.testing.assert_allclose(got, mlp_forward(theta, layout, x), rtol=1e-10)
    # by hand: two SiLU layers, then a purely linear one (outputs can be very negative)
    h = x
    for n, s in enumerate(layout.layers):
        w = theta[:, s.weight_offset:s.bias_offset].reshape(2, s.out_dim, s.in_dim)
        h = np.einsum("boi,bi->bo", w, h) + theta[:, s.bias_offset:s.end]
        if n < 2:
            h = h / (1 + np.exp(-h))
    np.testing.assert_allclose(got, h, rtol=1e-10)


@pytest.mark.parametrize("make", [lambda lay: HyPoGen(lay, 12, blocks=3, width=8, rank=2),
                                  lambda lay: HyperZeroHeads(lay, 12, width=16, rank=2)])
def test_factorised_weights_equal_their_dense_form(make):
    layout = ThetaLayout((10, 9, 8, 7))
    torch.manual_seed(3)
    with torch.no_grad():
        lowrank = make(layout)(torch.randn(5, 12))
        x = torch.randn(5, 10)
        np.testing.assert_allclose(lowrank.forward(x).numpy(), target_mlp(lowrank.dense(), layout, x).numpy(),
                                   atol=1e-5)


def test_every_generated_layer_gets_gradient():
    layout = ThetaLayout((10, 9, 8, 7))
    torch.manual_seed(0)
    hyper = HyPoGen(layout, 12, blocks=3, width=8, rank=2)
    theta = hyper(torch.randn(4, 12)).dense()
    theta.retain_grad()
    target_mlp(theta, layout, torch.randn(4, 10)).pow(2).sum().backward()
    for s in layout.layers:
        assert theta.grad[:, s.weight_offset:s.bias_offset].abs().sum() > 0
        assert theta.grad[:, s.bias_offset:s.end].abs().sum() > 0
    for decoder in hyper.decode:
        assert decoder.weight.grad.abs().sum() > 0
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in hyper.template.weights)
    assert hyper.steps.grad.abs().min() > 0  # every block's step size is used


def test_refinement_moves_theta_away_from_the_template():
    layout = ThetaLayout((10, 9, 8, 7))
    hyper = HyPoGen(layout, 12, blocks=2, width=8)
    with torch.no_grad():
        a, b = hyper(torch.randn(1, 12)).dense(), hyper(torch.randn(1, 12)).dense()
    assert (a - b).abs().max() > 1e-4  # the conditioning changes every layer's weights
    for s in layout.layers:
        assert (a - b)[:, s.weight_offset:s.end].abs().max() > 1e-4


def test_goal_variant_ignores_the_current_latent_and_full_does_not():
    z_prev, z_cur, z_goal, s_prev, s_cur = latents()
    other = torch.randn_like(z_cur)
    with torch.no_grad():
        goal = make_policy("goal")
        assert torch.equal(goal.theta(z_cur, z_goal).dense(), goal.theta(other, z_goal).dense())
        full = make_policy("full")
        assert not torch.allclose(full.theta(z_cur, z_goal).dense(), full.theta(other, z_goal).dense())


@pytest.mark.parametrize("variant", ["full", "goal", "gcbc", "hyperzero"])
def test_every_variant_acts_and_depends_on_the_goal(variant):
    policy = make_policy(variant)
    z_prev, z_cur, z_goal, s_prev, s_cur = latents()
    with torch.no_grad():
        a = policy.act(z_prev, z_cur, z_goal, s_prev, s_cur)
        b = policy.act(z_prev, z_cur, torch.randn_like(z_goal), s_prev, s_cur)
    assert a.shape == (4, 2, 8)
    assert not torch.allclose(a, b)


def test_baselines_have_a_comparable_parameter_count():
    counts = {v: count_parameters(make_policy(v, **{"gcbc_hidden": (96, 96)})) for v in ("full", "gcbc", "hyperzero")}
    assert 0.33 < counts["gcbc"] / counts["full"] < 3 and 0.33 < counts["hyperzero"] / counts["full"] < 3


def test_distance_hinge_is_zero_on_a_monotone_approach_and_positive_otherwise():
    goal = torch.zeros(1, 3)
    approach = torch.tensor([[3.0, 0, 0], [2.0, 0, 0], [1.0, 0, 0], [0.5, 0, 0]])
    g = goal.expand(3, -1)
    assert losses.distance_hinge_loss(approach[:-1], approach[1:], g) == 0
    away = approach.flip(0)
    assert losses.distance_hinge_loss(away[:-1], away[1:], g) > 0
    # a margin beta asks for progress: standing still costs beta
    still = torch.ones(2, 3)
    assert losses.distance_hinge_loss(still, still, torch.zeros(2, 3), margin=0.1) == pytest.approx(0.1)


def test_prediction_loss_does_not_pull_the_target_latent():
    z_next = torch.randn(4, 6, requires_grad=True)
    pred = torch.randn(4, 6, requires_grad=True)
    losses.prediction_loss(pred, z_next).backward()
    assert z_next.grad is None and pred.grad.abs().sum() > 0


def test_model_config_rejects_bad_values():
    from hypergoal.errors import ConfigError

    for raw, message in [
            ({"variant": "big"}, "variant must be one of 'full', 'goal', 'gcbc', 'hyperzero', got 'big'"),
            ({"latent_dim": 0}, "latent_dim must be positive, got 0"),
            ({"step_init": -0.1}, "step_init must be positive, got -0.1"),
            ({"latnet_dim": 3}, "latnet_dim is not a known key (known: variant, latent_dim,"),
            ({"encoder_keypoint_temperature": 0.0}, "encoder_keypoint_temperature must be positive, got 0.0"),
            ({"policy_hidden": [64, 64, 64]}, "policy_hidden must hold at most 2 values, got 3"),
            ({"policy_hidden": [64, 0]}, "policy_hidden.1 must be positive, got 0"),
            ({"gcbc_hidden": []}, "gcbc_hidden must hold at least 1 values, got 0")]:
        with pytest.raises(ConfigError) as err:
            ModelConfig.from_dict(raw)
        assert str(err.value).startswith(f"model config: {message}"), str(err.value)
    sharp = ModelConfig.from_dict({"encoder_keypoint_temperature": 8, "policy_hidden": [32, 16]})
    assert sharp.encoder_keypoint_temperature == 8.0 and sharp.policy_hidden == (32, 16)
    assert ModelConfig.from_dict(sharp.to_dict()) == sharp and sharp.to_dict()["policy_hidden"] == [32, 16]


def test_a_learned_keypoint_temperature_sharpens_the_softmax_and_is_trained():
    from hypergoal.training.modules.encoders import SpatialSoftmax

    plain, sharp = make_policy("gcbc").encoder, make_policy("gcbc", encoder_keypoint_temperature=8.0).encoder
    assert not hasattr(plain, "log_keypoint_temperature")  # checkpoints without it keep loading unchanged
    sharp.load_state_dict({**plain.state_dict(), "log_keypoint_temperature": sharp.log_keypoint_temperature.data})
    image = torch.zeros(1, 3, 32, 32)
    image[..., 4:8, 24:28] = 1.0  # one bright spot, up and to the right
    features = plain.net(image)
    torch.testing.assert_close(sharp.keypoint_logits(features), 8.0 * features)
    spot = torch.zeros(1, 1, 16, 16)
    spot[..., 2:4, 12:14] = 1.0
    soft, hard = SpatialSoftmax()(spot), SpatialSoftmax()(8.0 * spot)
    assert hard[0, 0] > soft[0, 0] + 0.3 and hard[0, 1] < soft[0, 1] - 0.3  # pulled onto the spot
    (sharp(image) * torch.linspace(-1.0, 1.0, 16)).sum().backward()  # a plain sum of a LayerNorm output is 0
    assert sharp.log_keypoint_temperature.grad is not None and sharp.log_keypoint_temperature.grad != 0


def test_photometric_jitter_draws_a_gain_per_image_and_pixel_noise():
    from hypergoal.training.modules.encoders import photometric_jitter

    g = torch.Generator().manual_seed(0)
    image = torch.full((400, 3, 8, 8), 0.5)
    assert photometric_jitter(image, 0.0, 0.0) is image
    gains = photometric_jitter(image, 0.15, 0.0, g)[:, 0, 0, 0] / 0.5
    assert gains.min() >= 0.85 - 1e-6 and gains.max() <= 1.15 + 1e-6 and gains.max() - gains.min() > 0.25
    same = photometric_jitter(image, 0.15, 0.0, g)
    assert torch.allclose(same, same[:, :1, :1, :1].expand_as(same))  # one gain per image, all of its pixels
    noisy = photometric_jitter(image, 0.0, 4.0, g)
    assert abs(float((noisy - 0.5).std()) * 255 - 4.0) < 0.1 and abs(float((noisy - 0.5).mean())) < 1e-3
    assert photometric_jitter(torch.ones(2, 3, 4, 4), 0.5, 20.0, g).max() <= 1.0  # clipped like camera pixels


def test_the_objective_jitters_images_only_while_training():
    from hypergoal.training.config import LossConfig
    from hypergoal.training.objective import Objective

    images = torch.randint(0, 256, (4, 64, 64, 3), dtype=torch.uint8, generator=torch.Generator().manual_seed(2))
    for brightness, noise, jittered in ((0.15, 4.0, True), (0.0, 0.0, False)):
        objective = Objective(make_policy("gcbc"), LossConfig(), None, 0, brightness, noise).train()
        assert (not torch.equal(objective._encode(images), objective._encode(images))) == jittered
        objective.eval()
        assert torch.equal(objective._encode(images), objective._encode(images))


def test_training_config_reads_and_checks_the_photometric_augmentation():
    from hypergoal.errors import ConfigError
    from hypergoal.training.config import TrainConfig, load_train_config

    raw = {**load_train_config().to_dict(), "augment_brightness": 0.15, "augment_pixel_noise_std": 4}
    cfg = TrainConfig.from_dict(raw)
    assert (cfg.augment_brightness, cfg.augment_pixel_noise_std) == (0.15, 4.0)
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match=r"^training config: augment_brightness must be below 1, got 1.5; "):
        TrainConfig.from_dict({**raw, "augment_brightness": 1.5})


def test_the_kept_checkpoint_still_loads_and_acts():
    """models/pick_place_d0_full.pt (18/20 closed loop) must stay readable by the current code."""
    from pathlib import Path

    from hypergoal.training.checkpoint import load_checkpoint
    from hypergoal.training.config import TrainConfig
    from hypergoal.training.trainer import build_policy

    ckpt = load_checkpoint(Path(__file__).resolve().parents[1] / "models" / "pick_place_d0_full.pt")
    cfg = TrainConfig.from_dict(ckpt["config"])
    policy = build_policy(cfg, ckpt["dims"])
    policy.load_state_dict(ckpt["state_dict"])
    image = torch.zeros(1, cfg.data.image_size_px, cfg.data.image_size_px, 3, dtype=torch.uint8)
    with torch.no_grad():
        z = policy.encode(image)
        actions = policy.act(z, z, z, torch.zeros(1, 8), torch.zeros(1, 8))
    assert actions.shape == (1, cfg.data.chunk, 8) and torch.isfinite(actions).all()
    assert ckpt["variant"] == "full" and ckpt["data_summary"]["demos"] == 200


def test_privileged_weights_scale_each_dimensions_error_and_are_checked():
    from hypergoal.errors import ConfigError
    from hypergoal.training.config import TrainConfig

    target, mean, scale = torch.tensor([[1.0, 2.0, 3.0]]), torch.zeros(3), torch.tensor([1.0, 1.0, 2.0])
    predicted = torch.tensor([[2.0, 2.0, 0.5]])  # standardised errors 1, 0, -1
    assert float(losses.privileged_loss(predicted, target, mean, scale)) == pytest.approx(2 / 3)
    weighted = losses.privileged_loss(predicted, target, mean, scale, torch.tensor([5.0, 1.0, 0.0]))
    assert float(weighted) == pytest.approx(5 / 3)
    cfg = TrainConfig.from_dict({"losses": {"privileged_weights": [1, 5, 5]}}).losses
    assert cfg.privileged_weights == (1.0, 5.0, 5.0) and cfg.to_dict()["privileged_weights"] == [1.0, 5.0, 5.0]
    from hypergoal.training.objective import Objective
    assert Objective(make_policy("gcbc"), cfg, None, 0).privileged_weights.tolist() == [1.0, 5.0, 5.0]
    raw = TrainConfig.from_dict({"losses": {"privileged_weights": [1, 5]}}).to_dict()
    assert TrainConfig.from_dict(raw).losses.privileged_weights == (1.0, 5.0)
    for bad, words in (([], " must hold at least 1 values"), ([1, -1], r"\.1 must be at least 0, got -1"),
                       ("5", " must be a list, got '5'"), ([True], r"\.0 must be a number, got True")):
        with pytest.raises(ConfigError, match=r"^training config: losses\.privileged_weights" + words):
            TrainConfig.from_dict({"losses": {"privileged_weights": bad}})
