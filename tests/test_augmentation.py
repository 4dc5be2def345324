"""The trainer's camera augmentation on real tensors (training/modules/encoders.py photometric_jitter): contrast,
white balance and blur each do what they say, in the order of hypergoal.perturbations.degrade; off is the identity
with the random stream untouched; the settings reach the objective through the trainer, and the bundle manifest's
accepted camera range, widened by them, holds real simulator frames degraded at the `strong` level."""

import glob
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from hypergoal.errors import ConfigError
from hypergoal.frame_stats import FrameMeter, STATISTICS, blur_sigma_at_camera, summarise
from hypergoal.perturbations import PhotometricDraw, degrade, draw_photometric, load_level
from hypergoal.training.config import TrainConfig, load_train_config
from hypergoal.training.modules.encoders import gaussian_blur, photometric_jitter, to_float_image

ROOT = Path(__file__).resolve().parents[1]
#: the example goal frames of every task: real simulator renders at the camera's 128 px
GOAL_FRAMES = np.stack([cv2.imread(f)[..., ::-1] for f in sorted(glob.glob(str(ROOT / "examples/**/goal.png"),
                                                                              recursive=True))])


def frames_64(n: int = 4) -> torch.Tensor:
    """The first ``n`` example goals at the encoder's 64 px, (n, 3, 64, 64) in [0, 1]."""
    small = np.stack([cv2.resize(f, (64, 64), interpolation=cv2.INTER_AREA) for f in GOAL_FRAMES[:n]])
    return to_float_image(torch.from_numpy(small))


def uniform_draws(seed: int, b: int, count: int) -> list[torch.Tensor]:
    """The first ``count`` per-image uniform draws (B,) of a generator seeded ``seed``, in the jitter's order."""
    g = torch.Generator().manual_seed(seed)
    return [torch.rand(b, generator=g) for _ in range(count)]


def laplacian_variance(image: torch.Tensor) -> torch.Tensor:
    """(B, 3, H, W) -> (B,) variance of the 4-neighbour Laplacian of the channel mean, inside a 1 px border."""
    grey = image.mean(1)
    lap = grey[:, 1:-1, :-2] + grey[:, 1:-1, 2:] + grey[:, :-2, 1:-1] + grey[:, 2:, 1:-1] - 4 * grey[:, 1:-1, 1:-1]
    return lap.flatten(1).var(1)


def test_off_is_the_identity_and_leaves_the_random_stream_as_it_was():
    image = frames_64()
    assert photometric_jitter(image, 0.0, 0.0, torch.Generator().manual_seed(0)) is image
    g, reference = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    out = photometric_jitter(image, 0.2, 4.0, g, contrast=0.0, white_balance=0.0, blur_sigma_px=0.0)
    # the gain-and-noise jitter as it was before contrast, white balance and blur existed
    gain = 1.0 + 0.2 * (2.0 * torch.rand(4, 1, 1, 1, generator=reference) - 1.0)
    before = (image * gain + torch.randn(image.shape, generator=reference) * (4.0 / 255.0)).clamp(0.0, 1.0)
    assert torch.equal(out, before)
    assert torch.equal(g.get_state(), reference.get_state())  # no extra draw when the new amounts are 0


def test_contrast_scales_each_images_spread_about_its_mean_by_the_drawn_factor():
    image = 0.25 + 0.5 * frames_64()  # inside [0.25, 0.75]: no clipping at 1 +- 0.2
    out = photometric_jitter(image, 0.0, 0.0, torch.Generator().manual_seed(7), contrast=0.2)
    _, u = uniform_draws(7, 4, 2)  # the gain's draw comes first (at brightness 0 it is 1), then the contrast's
    factor = 1.0 + 0.2 * (2.0 * u - 1.0)
    assert torch.allclose(out.mean(dim=(1, 2, 3)), image.mean(dim=(1, 2, 3)), atol=1e-6)
    ratio = out.std(dim=(1, 2, 3)) / image.std(dim=(1, 2, 3))
    assert torch.allclose(ratio, factor, atol=1e-5) and float((factor - 1).abs().min()) > 0.01


def test_white_balance_moves_red_up_and_blue_down_by_the_drawn_shift_and_leaves_green():
    image = 0.8 * frames_64()  # no clipping at red gain 1.1
    out = photometric_jitter(image, 0.0, 0.0, torch.Generator().manual_seed(11), white_balance=0.1)
    _, u = uniform_draws(11, 4, 2)
    shift = 0.1 * (2.0 * u - 1.0)
    means_before, means_after = image.mean(dim=(2, 3)), out.mean(dim=(2, 3))  # (B, 3)
    assert torch.allclose(means_after[:, 0] / means_before[:, 0], 1.0 + shift, atol=1e-5)
    assert torch.allclose(means_after[:, 2] / means_before[:, 2], 1.0 - shift, atol=1e-5)
    assert torch.equal(out[:, 1], image[:, 1])
    assert float(shift.abs().max()) > 0.03


def test_blur_is_opencvs_gaussian_at_the_drawn_sigma_lowers_sharpness_and_keeps_a_constant_image():
    image = frames_64()
    out = photometric_jitter(image, 0.0, 0.0, torch.Generator().manual_seed(5), blur_sigma_px=0.75)
    _, u = uniform_draws(5, 4, 2)
    sigma = 0.75 * u
    for k in range(4):  # the same blur OpenCV computes, replicated edges, 2 * ceil(3 * 0.75) + 1 = 7 taps
        ref = cv2.GaussianBlur(image[k].permute(1, 2, 0).numpy(), (7, 7), sigmaX=float(sigma[k]),
                               borderType=cv2.BORDER_REPLICATE)
        assert np.abs(ref - out[k].permute(1, 2, 0).numpy()).max() < 1e-5
    lowered = laplacian_variance(out) / laplacian_variance(image)
    assert bool((lowered <= 1.0 + 1e-6).all())
    assert bool((lowered[sigma > 0.4] < 0.6).all()) and int((sigma > 0.4).sum()) >= 2  # a sigma near 0 barely blurs
    constant = torch.full((3, 3, 64, 64), 0.37)
    assert torch.allclose(gaussian_blur(constant, torch.tensor([0.0, 0.4, 2.0]), 2.0), constant, atol=1e-6)
    assert torch.equal(gaussian_blur(image, torch.zeros(4), 0.75), image)  # sigma 0 leaves the image alone


def test_the_order_is_degrades_gain_contrast_white_balance_blur():
    """All four on (noise off, so both sides are deterministic): the training jitter of a frame equals
    ``degrade`` with the same draw, within degrade's uint8 rounding, away from the 3 px border where their edge
    rules differ (replicated here, reflected there)."""
    frame = cv2.resize(GOAL_FRAMES[0], (64, 64), interpolation=cv2.INTER_AREA)
    image = to_float_image(torch.from_numpy(frame[None]))
    out = photometric_jitter(image, 0.3, 0.0, torch.Generator().manual_seed(9), contrast=0.2, white_balance=0.1,
                             blur_sigma_px=0.75)
    g, c, w, s = [float(v) for v in uniform_draws(9, 1, 4)]
    draw = PhotometricDraw(gain=1 + 0.3 * (2 * g - 1), contrast=1 + 0.2 * (2 * c - 1),
                           white_balance_rgb=(1 + 0.1 * (2 * w - 1), 1.0, 1 - 0.1 * (2 * w - 1)),
                           blur_sigma_px=0.75 * s)
    level = load_level("strong")
    no_noise = type(level)(brightness=0.3, contrast=0.2, white_balance=0.1, blur_sigma_px=(0.0, 0.75))
    expected = degrade(frame, no_noise, draw, np.random.default_rng(0)).astype(np.float32) / 255.0
    got = out[0].permute(1, 2, 0).numpy()
    assert np.abs(got - expected)[3:-3, 3:-3].max() <= 1.01 / 255.0
    assert np.abs(got - frame / 255.0).max() > 0.1  # the draw did change the frame


@pytest.mark.parametrize(("key", "value", "words"), [
    ("augment_contrast", 1.0, "augment_contrast must be below 1, got 1.0"),
    ("augment_white_balance", -0.1, "augment_white_balance must be at least 0, got -0.1"),
    ("augment_blur_sigma_px", 12.0, "augment_blur_sigma_px must be at most 10.0, got 12.0"),
])
def test_out_of_range_amounts_are_refused_in_one_sentence(key, value, words):
    with pytest.raises(ConfigError, match=f"^training config: {words}") as err:
        TrainConfig.from_dict({key: value})
    assert "\n" not in str(err.value)


def test_old_configs_read_the_new_amounts_as_off_and_a_checkpoint_keeps_them():
    assert (TrainConfig().augment_contrast, TrainConfig().augment_white_balance,
            TrainConfig().augment_blur_sigma_px) == (0.0, 0.0, 0.0)
    cfg = load_train_config(ROOT / "config/train/task_chunk8_sharp_aug_strong.yaml")
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg


def test_the_trainer_hands_the_configs_amounts_to_the_objective(tmp_path):
    from hypergoal.training.trainer import Trainer
    from tests.train_fixtures import TINY_CONFIG, write_demos

    demos = write_demos(tmp_path / "d.hdf5", demos=4, frames=12)
    cfg = TrainConfig.from_dict({**TINY_CONFIG, "augment_contrast": 0.2, "augment_white_balance": 0.1,
                                 "augment_blur_sigma_px": 0.75, "augment_brightness": 0.3,
                                 "augment_pixel_noise_std": 8})
    objective = Trainer(cfg, [demos], tmp_path / "m.pt", progress_bar=False).objective
    assert (objective.contrast, objective.white_balance, objective.blur_sigma_px) == (0.2, 0.1, 0.75)
    assert (objective.brightness, objective.pixel_noise_std) == (0.3, 8.0)


@pytest.mark.parametrize("recipe", ["task_chunk8_sharp_aug_strong.yaml", "stack_strong.yaml"])
def test_the_strong_recipes_carry_the_strong_levels_amounts(recipe):
    cfg = load_train_config(ROOT / "config/train" / recipe)
    strong = load_level("strong")
    assert (cfg.augment_brightness, cfg.augment_pixel_noise_std) == (strong.brightness, strong.pixel_noise_std)
    assert (cfg.augment_contrast, cfg.augment_white_balance) == (strong.contrast, strong.white_balance)
    camera_px = 128  # config/sim.yaml's camera, resized to data.image_size_px for the encoder
    assert blur_sigma_at_camera(cfg.augment_blur_sigma_px, camera_px, cfg.data.image_size_px) == \
        strong.blur_sigma_px[1]
    assert cfg.augment_pad_px == 5 and cfg.stages.pretrain_epochs == 6


# -- the manifest's accepted range -------------------------------------------------------------------------------

def _strong_summary(**amounts) -> dict:
    return summarise([GOAL_FRAMES], source="the example goals", **amounts)


STRONG = dict(brightness=0.3, pixel_noise_std=8.0, contrast=0.2, white_balance=0.1,
              blur_sigma_camera_px=blur_sigma_at_camera(0.75, 128, 64))


#: degrade casts to uint8 by truncation, which lowers a channel mean by up to 1 (0-255 units; 0.5 on average); the
#: trainer's float frames are not truncated
MEAN_TRUNCATION = 1.0


def _outside(accepted: dict, stats: np.ndarray) -> list[str]:
    """The statistics of ``stats`` (N, 8) outside the ``accepted`` range (the means less their truncation), by
    name."""
    bad, k = [], 0
    for name, width in STATISTICS:
        if name != "saturated_fraction":  # not widened by the augmentation
            low, high = (np.atleast_1d(accepted[name][b]) for b in ("low", "high"))
            if name == "channel_mean":
                low = low - MEAN_TRUNCATION
            values = stats[:, k:k + width]
            bad += [name] * int(np.sum((values < low) | (values > high)))
        k += width
    return bad


def _degraded_stats(frames: np.ndarray, seed: int) -> np.ndarray:
    """The statistics of each of ``frames`` degraded by hypergoal.perturbations at the strong level without its
    JPEG (not augmented), at the ends of each of its draws and at random draws."""
    level = load_level("strong")
    level = type(level)(**{**level.values(), "jpeg_quality": None, "blur_sigma_px": tuple(level.blur_sigma_px)})
    draws = [PhotometricDraw(gain=g, contrast=c, white_balance_rgb=(1 + w, 1.0, 1 - w), blur_sigma_px=s)
             for g in (0.7, 1.3) for c in (0.8, 1.2) for w in (-0.1, 0.1) for s in (0.0, 1.5)]
    rng = np.random.default_rng(seed)
    draws += [draw_photometric(level, rng) for _ in range(16)]
    meter = FrameMeter()
    return np.stack([meter.measure(degrade(f, level, d, rng)) for d in draws for f in frames])


def test_the_accepted_range_holds_frames_degraded_at_the_strong_level():
    section = _strong_summary(**STRONG)
    assert section["augmentation"] == {"brightness": 0.3, "contrast": 0.2, "pixel_noise_std": 8.0,
                                       "white_balance": 0.1, "blur_sigma_camera_px": 1.5}
    stats = _degraded_stats(GOAL_FRAMES, seed=1)
    # the 1st-99th percentile of the frames' own statistics make the range seen: the degraded frames' range too
    lo, hi = np.percentile(stats, [1, 99], axis=0)
    assert _outside(section["accepted"], np.stack([lo, hi])) == []
    # and the widening is what holds them: without the new amounts, the blurred, shifted, contrasted frames fall out
    narrow = _strong_summary(brightness=0.3, pixel_noise_std=8.0)
    missed = _outside(narrow["accepted"], np.stack([lo, hi]))
    assert "sharpness" in missed and "channel_mean" in missed


def test_blur_lowers_the_sharpness_bound_as_measured_on_the_blurred_frames():
    clean = _strong_summary()
    blurred = _strong_summary(blur_sigma_camera_px=1.5)
    meter = FrameMeter()
    blurred_sharpness = [meter.measure(cv2.GaussianBlur(f, (0, 0), 1.5, borderType=cv2.BORDER_REPLICATE))[6]
                         for f in GOAL_FRAMES]
    assert blurred["accepted"]["sharpness"]["low"] == pytest.approx(np.percentile(blurred_sharpness, 1), rel=0.05)
    assert blurred["accepted"]["sharpness"]["low"] < 0.5 * clean["accepted"]["sharpness"]["low"]
    assert blurred["accepted"]["sharpness"]["high"] == clean["accepted"]["sharpness"]["high"]
    assert blurred["seen"] == clean["seen"]  # the range seen is the frames' own


def test_the_exporter_records_the_new_amounts_with_the_blur_at_the_cameras_resolution(tmp_path):
    from hypergoal.export.bundle import export_bundle
    from hypergoal.manifest import read_manifest
    from tests.export_fixtures import make_checkpoint
    from tests.train_fixtures import write_demos

    demos = write_demos(tmp_path / "demos.hdf5", demos=8, frames=20)  # 64 px frames, the tiny config's 32 px encoder
    ckpt = make_checkpoint(tmp_path / "gcbc.pt", "gcbc", demos, seed=5)
    raw = torch.load(ckpt, weights_only=False)
    raw["config"] = {**raw["config"], "augment_contrast": 0.2, "augment_white_balance": 0.1,
                     "augment_blur_sigma_px": 0.75}
    torch.save(raw, ckpt)
    export_bundle(ckpt, tmp_path / "b", epsilon=1e-6, log=lambda *_: None)
    camera = read_manifest(tmp_path / "b").doc.camera
    assert (camera.augmentation.contrast, camera.augmentation.white_balance) == (0.2, 0.1)
    assert camera.augmentation.blur_sigma_camera_px == pytest.approx(1.5)  # 0.75 px at 32 px is 1.5 px at 64 px
    assert camera.accepted.sharpness.low < camera.seen.sharpness.low
    assert camera.accepted.channel_mean.high[0] > camera.seen.channel_mean.high[0]  # red up by 1.1


def test_the_upgrade_tool_reads_the_amounts_through_the_recipes_extends_chain():
    from hypergoal.export.upgrade import augmentation_of

    amounts = augmentation_of(ROOT / "config/train/stack_strong.yaml", None)
    assert amounts == {"brightness": 0.3, "contrast": 0.2, "pixel_noise_std": 8.0, "white_balance": 0.1,
                       "blur_sigma_px": 0.75}
