"""Camera perturbation levels (config/eval/perturbations.yaml) and the frame degradations of hypergoal.perturbations,
on frames the real simulator renders; the --perturb text; the results table's column of a perturbed report."""

import dataclasses
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from hypergoal.errors import ConfigError, UsageError
from hypergoal.evaluation.evaluate import GOAL_PHOTO_RNG_STREAM, perturbed_goal
from hypergoal.perturbations import (CameraPerturbation, PhotometricDraw, degrade, draw_photometric, load_level,
                                     load_levels, parse_perturb, perturb_folder)
from hypergoal.sim_bridge.sim_arm import CAMERA_RNG_STREAM, SimArm

ROOT = Path(__file__).resolve().parents[1]
#: what --perturb camera applied before the levels were configuration (evaluation/evaluate.py's constant then)
OLD_CAMERA_PERTURBATION = {"pixel_noise_std": 4.0, "brightness": 0.15, "pose_jitter_m": 0.01, "pose_jitter_rad": 0.02}
OFF = {"contrast": 0.0, "white_balance": 0.0, "blur_sigma_px": (0.0, 0.0), "jpeg_quality": None}


@pytest.fixture(scope="module")
def frame():
    """The front camera's first frame of pick_place d0 seed 3, (128, 128, 3) uint8, unperturbed."""
    with SimArm() as sim:
        return sim.reset("pick_place", "d0", 3).image


def only(**fields) -> PhotometricDraw:
    return PhotometricDraw(**fields)


def test_levels_load_with_the_issue_values():
    levels = load_levels()
    assert list(levels) == ["mild", "standard", "strong"]
    assert dataclasses.asdict(levels["mild"]) == {"pixel_noise_std": 2.0, "brightness": 0.05, "pose_jitter_m": 0.005,
                                                  "pose_jitter_rad": 0.01, **OFF}
    strong = load_level("strong")
    assert (strong.brightness, strong.pixel_noise_std, strong.pose_jitter_m, strong.pose_jitter_rad) == \
        (0.30, 8.0, 0.02, 0.04)
    assert strong.contrast == 0.20 and strong.white_balance == 0.10
    assert strong.blur_sigma_px == (0.0, 1.5) and strong.jpeg_quality == (30, 90)


def test_standard_is_the_old_camera_perturbation():
    assert dataclasses.asdict(load_level("standard")) == {**OLD_CAMERA_PERTURBATION, **OFF}
    assert parse_perturb("camera").camera == parse_perturb("camera:standard").camera == load_level("standard")


def test_standard_frames_are_byte_for_byte_what_the_old_camera_rendered():
    """The old SimArm: pose draw (2 x 3 uniforms), gain 1 + U(-b, b), then per frame float32 gain and N(0, sigma)
    noise from the same stream, clipped and truncated to uint8. The level through degrade gives the same bytes."""
    standard = load_level("standard")
    seed = 5
    with SimArm(camera_perturbation=standard) as new, SimArm(camera_perturbation=standard.pose_only()) as clean:
        frames = [new.reset("reach", "d0", seed).image, new.render()]
        raw = [clean.reset("reach", "d0", seed).image, clean.render()]
    rng = np.random.default_rng([seed, CAMERA_RNG_STREAM])
    rng.uniform(-0.01, 0.01, 3), rng.uniform(-0.02, 0.02, 3)
    gain = 1.0 + rng.uniform(-0.15, 0.15)
    for got, image in zip(frames, raw):
        noisy = image.astype(np.float32) * gain
        noisy += rng.normal(0.0, 4.0, image.shape)
        assert np.array_equal(got, np.clip(noisy, 0, 255).astype(np.uint8))
    assert not np.array_equal(frames[0], frames[1])  # fresh noise each frame


def test_brightness_scales_the_mean(frame):
    p = CameraPerturbation(brightness=0.3)
    darker = degrade(frame, p, only(gain=0.8), np.random.default_rng(0))
    assert darker.mean() == pytest.approx(0.8 * frame.mean(), abs=0.6)  # truncation to uint8 loses < 1


def test_contrast_keeps_the_mean_and_scales_the_spread(frame):
    p = CameraPerturbation(contrast=0.2)
    flat = degrade(frame, p, only(contrast=0.8), np.random.default_rng(0)).astype(float)
    assert flat.mean() == pytest.approx(frame.mean(), abs=0.6)
    assert flat.std() == pytest.approx(0.8 * frame.std(), rel=0.02)


def test_white_balance_shifts_red_and_blue_in_opposite_directions(frame):
    p = CameraPerturbation(white_balance=0.1)
    means = lambda image: image.reshape(-1, 3).astype(float).mean(axis=0)  # noqa: E731
    r0, g0, b0 = means(frame)
    warm = means(degrade(frame, p, only(white_balance_rgb=(1.1, 1.0, 0.9)), np.random.default_rng(0)))
    cool = means(degrade(frame, p, only(white_balance_rgb=(0.9, 1.0, 1.1)), np.random.default_rng(0)))
    assert warm[0] > r0 + 5 and warm[2] < b0 - 5 and abs(warm[1] - g0) < 0.6
    assert cool[0] < r0 - 5 and cool[2] > b0 + 5


def test_blur_lowers_sharpness(frame):
    sharpness = lambda image: cv2.Laplacian(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), cv2.CV_64F).var()  # noqa: E731
    p = CameraPerturbation(blur_sigma_px=(0.0, 1.5))
    blurred = degrade(frame, p, only(blur_sigma_px=1.5), np.random.default_rng(0))
    assert sharpness(blurred) < 0.5 * sharpness(frame)
    assert blurred.mean() == pytest.approx(frame.mean(), abs=1.0)


def test_jpeg_at_low_quality_changes_the_bytes_but_keeps_the_mean(frame):
    p = CameraPerturbation(jpeg_quality=(10, 10))
    compressed = degrade(frame, p, only(jpeg_quality=10), np.random.default_rng(0))
    assert compressed.shape == frame.shape and compressed.dtype == np.uint8
    assert (compressed != frame).mean() > 0.3
    assert np.abs(compressed.astype(float) - frame).mean() > 1.0
    assert compressed.mean() == pytest.approx(frame.mean(), abs=1.5)
    high = degrade(frame, CameraPerturbation(jpeg_quality=(95, 95)), only(jpeg_quality=95), np.random.default_rng(0))
    assert np.abs(high.astype(float) - frame).mean() < np.abs(compressed.astype(float) - frame).mean()


def test_pixel_noise_has_its_sigma(frame):
    noisy = degrade(frame, CameraPerturbation(pixel_noise_std=8.0), only(), np.random.default_rng(0))
    inside = (frame > 30) & (frame < 225)  # away from clipping
    diff = noisy.astype(float)[inside] - frame[inside]
    assert diff.std() == pytest.approx(8.0, rel=0.05) and abs(diff.mean() + 0.5) < 0.2  # truncation: -0.5


def test_nothing_on_returns_the_frame(frame):
    out = degrade(frame, CameraPerturbation(pose_jitter_m=0.01), only(gain=1.3), np.random.default_rng(0))
    assert np.array_equal(out, frame) and out is not frame
    with pytest.raises(ValueError, match="uint8 \\(H, W, 3\\)"):
        degrade(frame.astype(np.float32), CameraPerturbation(brightness=0.1), only(), np.random.default_rng(0))


def test_draws_stay_inside_the_level_and_off_degradations_draw_nothing():
    strong = load_level("strong")
    draws = [draw_photometric(strong, np.random.default_rng([s, 1])) for s in range(2000)]
    gains, contrasts = np.array([d.gain for d in draws]), np.array([d.contrast for d in draws])
    shifts = np.array([d.white_balance_rgb[0] - 1 for d in draws])
    assert gains.min() >= 0.7 and gains.max() <= 1.3 and gains.max() - gains.min() > 0.5
    assert contrasts.min() >= 0.8 and contrasts.max() <= 1.2 and contrasts.max() - contrasts.min() > 0.3
    assert np.allclose([d.white_balance_rgb[2] - 1 for d in draws], -shifts) and np.abs(shifts).max() <= 0.1
    assert all(0 <= d.blur_sigma_px <= 1.5 for d in draws) and max(d.blur_sigma_px for d in draws) > 1.3
    qualities = {d.jpeg_quality for d in draws}
    assert min(qualities) >= 30 and max(qualities) <= 90 and {30, 90} <= qualities
    # the standard level draws one number (the gain), so the per-frame noise follows where it always did
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    draw_photometric(load_level("standard"), a)
    b.uniform()
    assert a.normal() == b.normal()
    off = draw_photometric(CameraPerturbation(), np.random.default_rng(0))
    assert off == PhotometricDraw()


def test_same_seed_same_bytes_other_seed_other_frame():
    strong = load_level("strong")
    with SimArm(camera_perturbation=strong) as sim:
        first = [sim.reset("reach", "d0", 11).image, sim.render()]
        again = [sim.reset("reach", "d0", 11).image, sim.render()]
        other = sim.reset("reach", "d0", 12).image
    assert all(np.array_equal(x, y) for x, y in zip(first, again))
    assert not np.array_equal(first[0], other)


def test_the_goal_photo_has_its_own_draw(frame):
    strong = load_level("strong")
    goal = perturbed_goal(frame, strong, 4)
    assert np.array_equal(goal, perturbed_goal(frame, strong, 4))
    assert not np.array_equal(goal, perturbed_goal(frame, strong, 5))
    live = np.random.default_rng([4, CAMERA_RNG_STREAM])  # the live camera's stream of the same seed
    assert not np.array_equal(goal, degrade(frame, strong, draw_photometric(strong, live), live))
    own = np.random.default_rng([4, GOAL_PHOTO_RNG_STREAM])
    assert np.array_equal(goal, degrade(frame, strong, draw_photometric(strong, own), own))


def test_perturb_texts():
    cases = {"none": ("none", None, None), "camera": ("camera", "standard", "camera"),
             "camera:standard": ("camera", "standard", "camera"),
             "camera:strong": ("camera:strong", "strong", "camera-strong"),
             "noise:8, brightness:0.3": ("brightness:0.3,noise:8", None, "brightness-0.3_noise-8"),
             "blur:strong": ("blur:strong", None, "blur-strong"), "jpeg:30-90": ("jpeg:30-90", None, "jpeg-30-90"),
             "blur:1.0": ("blur:1", None, "blur-1"), "pose:0.01/0.02": ("pose:0.01/0.02", None, "pose-0.01-0.02")}
    for text, (name, level, folder) in cases.items():
        p = parse_perturb(text)
        assert (p.name, p.level) == (name, level), text
        assert perturb_folder(p, parse_perturb("none")) == folder, text
    assert parse_perturb("blur:strong").camera == CameraPerturbation(blur_sigma_px=(0.0, 1.5))
    assert parse_perturb("pose:strong").camera == CameraPerturbation(pose_jitter_m=0.02, pose_jitter_rad=0.04)
    assert parse_perturb("jpeg:50").camera.jpeg_quality == (50, 50)
    assert perturb_folder(parse_perturb("camera:strong"), parse_perturb("camera")) == "camera-strong_goal-camera"
    assert perturb_folder(parse_perturb("none"), parse_perturb("camera:mild")) == "goal-camera-mild"
    header = parse_perturb("camera:strong").header()
    assert header["perturb_level"] == "strong" and header["camera_perturbation"]["jpeg_quality"] == [30, 90]


@pytest.mark.parametrize("text, words", [
    ("camera:wild", "unknown camera perturbation level 'wild'; the levels are: mild, standard, strong"),
    ("sharpness:2", "'sharpness:2' is not none, camera, camera:LEVEL"),
    ("brightness", "'brightness' is not none"),
    ("brightness:1.5", "brightness must be below 1, got 1.5"),
    ("jpeg:0-50", "jpeg_quality must be [low, high] with 1 <= low <= high <= 100"),
    ("jpeg:30.5", "jpeg qualities are whole numbers"),
    ("blur:2-1", "blur_sigma_px must be [low, high]"),
    ("blur:lots", "blur takes a level name (mild, standard, strong) or a sigma range"),
    ("noise:2,noise:4", "noise is given twice"),
])
def test_bad_perturb_texts_are_one_sentence(text, words):
    with pytest.raises(UsageError) as err:
        parse_perturb(text)
    message = str(err.value)
    assert words in message and message.endswith(".") and "\n" not in message


def test_a_bad_levels_file_names_its_key(tmp_path):
    raw = yaml.safe_load((ROOT / "config" / "eval" / "perturbations.yaml").read_text())
    raw["levels"]["strong"]["jpeg_quality"] = [0, 90]
    bad = tmp_path / "p.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="levels.strong.jpeg_quality must be \\[low, high\\]"):
        load_levels(bad)
    del raw["levels"]["standard"]
    raw["levels"]["strong"]["jpeg_quality"] = [30, 90]
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="must hold the level 'standard'"):
        load_levels(bad)


def test_the_levels_file_passes_its_committed_schema():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((ROOT / "docs" / "schemas" / "perturbations.schema.json").read_text())
    raw = yaml.safe_load((ROOT / "config" / "eval" / "perturbations.yaml").read_text())
    jsonschema.Draft202012Validator(schema).validate(raw)
    raw["levels"]["mild"]["brightness"] = 1.2
    assert not jsonschema.Draft202012Validator(schema).is_valid(raw)


def test_a_bad_level_on_the_command_line_is_a_usage_error():
    for option in ("--perturb", "--perturb-goal"):
        proc = subprocess.run([sys.executable, "-m", "hypergoal.evaluation.evaluate", "--task", "reach",
                               "--difficulty", "d0", "--out", "unused.json", option, "camera:wild"],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip().splitlines() == [
            "error: unknown camera perturbation level 'wild'; the levels are: mild, standard, strong "
            "(config/eval/perturbations.yaml)."]


def _results_table():
    spec = importlib.util.spec_from_file_location("results_table", ROOT / "bench" / "results_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_results_table_columns_of_old_and_new_reports():
    column = _results_table().column
    for path in sorted((ROOT / "docs" / "results" / "camera").glob("*.json")):  # committed before the levels
        assert column(json.loads(path.read_text())) == "d0, camera", path
    assert column({"difficulty": "d1"}) == "d1"
    assert column({"difficulty": "d0", "perturb": "camera:strong", "perturb_goal": "camera"}) == \
        "d0, camera:strong, goal camera"
    assert column({"difficulty": "d2", "perturb": "none", "perturb_goal": "camera:mild"}) == "d2, goal camera:mild"
