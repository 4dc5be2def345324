"""Camera perturbations for robustness evaluation: the levels of ``config/eval/perturbations.yaml`` and the frame
degradations (numpy and OpenCV only; the simulator moves the camera itself for the pose jitter).

A :class:`CameraPerturbation` holds the bounds of every degradation (all off by default). Per episode,
:func:`draw_photometric` draws a :class:`PhotometricDraw` (image gain, contrast factor, white-balance shift, blur
sigma, JPEG quality) from those bounds; per frame, :func:`degrade` applies that draw, then fresh pixel noise and the
JPEG compression, to a uint8 (H, W, 3) RGB frame::

    p = load_level("strong")
    rng = np.random.default_rng([seed, stream])
    draw = draw_photometric(p, rng)
    frame = degrade(frame, p, draw, rng)          # every frame of the episode, with the same draw and rng

:func:`parse_perturb` reads the ``--perturb`` text of ``hypergoal-eval`` and ``hypergoal-grid``: ``none``,
``camera`` (the ``standard`` level), ``camera:LEVEL`` (a whole level), or single degradations ``NAME:VALUE`` joined
by commas, where VALUE is a number (``brightness:0.3``), a range (``blur:0.5-1.5``, ``jpeg:30-90``), ``M/RAD`` for
the pose (``pose:0.01/0.02``) or a level name, which takes that degradation alone from the level
(``blur:strong``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hypergoal.config import config_path, load_config_file
from hypergoal.errors import UsageError
from hypergoal.schema import Invalid, parse, spec, to_plain

#: the levels file, under the installed config/ folder
LEVELS_FILE = "eval/perturbations.yaml"
#: the level ``--perturb camera`` applies
DEFAULT_LEVEL = "standard"
#: the largest blur sigma a level or --perturb may ask for [px]
BLUR_SIGMA_MAX_PX = 20.0
#: a level's name: lower-case letters, digits and _
LEVEL_NAME = r"[a-z][a-z0-9_]{0,31}"


@dataclass(frozen=True)
class CameraPerturbation:
    """Camera degradations for robustness evaluation (all off by default): bounds of uniform per-episode draws,
    except the pixel noise (per frame).

    ``pixel_noise_std``: Gaussian noise on pixel values [0-255 units], drawn anew each frame; ``brightness``: each
    episode's image gain is drawn from [1 - b, 1 + b]; ``pose_jitter_m`` [m] / ``pose_jitter_rad`` [rad]: bounds of
    the per-episode camera offset (uniform per axis) and rotation (uniform per axis-angle component);
    ``contrast``: the spread about the frame's mean is scaled by a factor drawn from [1 - c, 1 + c];
    ``white_balance``: a warm/cool shift w drawn from [-W, W], red gain 1 + w, blue gain 1 - w; ``blur_sigma_px``:
    Gaussian blur sigma drawn from [low, high] [px] ([0, 0]: off); ``jpeg_quality``: every frame JPEG-compressed at a
    quality drawn from [low, high] (None: off).
    """

    pixel_noise_std: float = spec("Gaussian pixel noise, drawn each frame [0-255 units]", default=0.0, ge=0,
                                  le=255)
    brightness: float = spec("per-episode image gain drawn from [1 - b, 1 + b]", default=0.0, ge=0, lt=1)
    pose_jitter_m: float = spec("per-episode camera offset, uniform per axis in +- this [m]", default=0.0, ge=0,
                                le=0.2)
    pose_jitter_rad: float = spec("per-episode camera rotation, uniform per axis-angle component in +- this [rad]",
                                  default=0.0, ge=0, le=0.5)
    contrast: float = spec("per-episode contrast factor drawn from [1 - c, 1 + c], about the frame's mean",
                           default=0.0, ge=0, lt=1)
    white_balance: float = spec("per-episode warm/cool shift w drawn from [-W, W]: red gain 1 + w, blue gain 1 - w",
                                default=0.0, ge=0, lt=1)
    blur_sigma_px: tuple[float, float] = spec("per-episode Gaussian blur sigma drawn from [low, high] [px]; "
                                              "[0, 0] is off", default=(0.0, 0.0))
    jpeg_quality: tuple[int, int] | None = spec("JPEG compression of every frame at a per-episode quality drawn "
                                                "from [low, high] (1-100); null is off", default=None)

    def check(self) -> None:
        low, high = self.blur_sigma_px
        if not 0 <= low <= high <= BLUR_SIGMA_MAX_PX:
            raise Invalid("blur_sigma_px", f"must be [low, high] with 0 <= low <= high <= {BLUR_SIGMA_MAX_PX:g}, "
                                           f"got [{low:g}, {high:g}]")
        if self.jpeg_quality is not None:
            low, high = self.jpeg_quality
            if not 1 <= low <= high <= 100:
                raise Invalid("jpeg_quality", f"must be [low, high] with 1 <= low <= high <= 100, got [{low}, {high}]")

    @property
    def degrades_frames(self) -> bool:
        """Whether :func:`degrade` changes a frame (anything but the pose is on)."""
        return (self.pixel_noise_std > 0 or self.brightness > 0 or self.contrast > 0 or self.white_balance > 0
                or self.blur_sigma_px[1] > 0 or self.jpeg_quality is not None)

    def pose_only(self) -> CameraPerturbation:
        """The pose jitter alone (what the simulator's camera does), the frame degradations off."""
        return CameraPerturbation(pose_jitter_m=self.pose_jitter_m, pose_jitter_rad=self.pose_jitter_rad)

    def values(self) -> dict:
        """Every field as plain JSON values (a report header's record)."""
        return to_plain(self)


@dataclass(frozen=True)
class PerturbationsFile:
    """``config/eval/perturbations.yaml``: the named camera perturbation levels of ``--perturb camera:LEVEL``."""

    levels: dict[str, CameraPerturbation] = spec("level name -> its degradations", pattern=LEVEL_NAME, min_items=1)

    def check(self) -> None:
        if DEFAULT_LEVEL not in self.levels:
            raise Invalid("levels", f"must hold the level {DEFAULT_LEVEL!r}, which --perturb camera applies")


@dataclass(frozen=True)
class PhotometricDraw:
    """One episode's draw: image ``gain``, ``contrast`` factor, ``white_balance_rgb`` channel gains (3,),
    ``blur_sigma_px`` [px] (0: no blur) and ``jpeg_quality`` (None: no compression)."""

    gain: float = 1.0
    contrast: float = 1.0
    white_balance_rgb: tuple[float, float, float] = (1.0, 1.0, 1.0)
    blur_sigma_px: float = 0.0
    jpeg_quality: int | None = None


def load_levels(path: Path | str | None = None) -> dict[str, CameraPerturbation]:
    """Level name -> perturbation, from ``config/eval/perturbations.yaml`` (or ``path``), validated."""
    doc = load_config_file(PerturbationsFile, path or config_path(LEVELS_FILE), f"config/{LEVELS_FILE}")
    return dict(doc.levels)


def load_level(name: str, path: Path | str | None = None) -> CameraPerturbation:
    """The level ``name`` (mild, standard, strong) of the levels file; an unknown name is a UsageError listing the
    names."""
    levels = load_levels(path)
    if name not in levels:
        raise UsageError(f"unknown camera perturbation level {name!r}; the levels are: {', '.join(levels)} "
                         f"(config/{LEVELS_FILE}).")
    return levels[name]


def draw_photometric(p: CameraPerturbation, rng: np.random.Generator) -> PhotometricDraw:
    """One episode's photometric draw from the bounds of ``p``. The gain is always drawn (one number, as the
    simulator's camera stream always did); each other degradation only when it is on."""
    gain = 1.0 + rng.uniform(-p.brightness, p.brightness)
    contrast = 1.0 + rng.uniform(-p.contrast, p.contrast) if p.contrast > 0 else 1.0
    shift = rng.uniform(-p.white_balance, p.white_balance) if p.white_balance > 0 else 0.0
    blur = float(rng.uniform(*p.blur_sigma_px)) if p.blur_sigma_px[1] > 0 else 0.0
    quality = int(rng.integers(p.jpeg_quality[0], p.jpeg_quality[1] + 1)) if p.jpeg_quality is not None else None
    return PhotometricDraw(gain=float(gain), contrast=float(contrast),
                           white_balance_rgb=(1.0 + shift, 1.0, 1.0 - shift), blur_sigma_px=blur,
                           jpeg_quality=quality)


def degrade(image_u8_hwc: np.ndarray, p: CameraPerturbation, draw: PhotometricDraw,
            rng: np.random.Generator) -> np.ndarray:
    """``image_u8_hwc`` (H, W, 3) uint8 RGB as the perturbed camera sees it, a new (H, W, 3) uint8 array: the
    episode's ``draw`` (gain, contrast about the frame's mean, white balance, Gaussian blur), then pixel noise of
    ``p.pixel_noise_std`` drawn from ``rng``, clipped to [0, 255], then JPEG at the draw's quality. A perturbation
    that degrades nothing returns the frame unchanged (a copy)."""
    image = np.asarray(image_u8_hwc)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"degrade needs a uint8 (H, W, 3) frame, got {image.dtype} {image.shape}; pass the "
                         f"camera's RGB image.")
    if not p.degrades_frames:
        return image.copy()
    import cv2

    x = image.astype(np.float32) * draw.gain
    if draw.contrast != 1.0:
        mean = x.mean()
        x = (x - mean) * np.float32(draw.contrast) + mean
    if draw.white_balance_rgb != (1.0, 1.0, 1.0):
        x *= np.asarray(draw.white_balance_rgb, np.float32)
    if draw.blur_sigma_px > 0:
        x = cv2.GaussianBlur(x, (0, 0), sigmaX=draw.blur_sigma_px, borderType=cv2.BORDER_REFLECT_101)
    if p.pixel_noise_std > 0:
        x += rng.normal(0.0, p.pixel_noise_std, image.shape)
    out = np.clip(x, 0, 255).astype(np.uint8)
    if draw.jpeg_quality is not None:
        ok, encoded = cv2.imencode(".jpg", np.ascontiguousarray(out[..., ::-1]),
                                   [cv2.IMWRITE_JPEG_QUALITY, draw.jpeg_quality])
        if not ok:
            raise RuntimeError("OpenCV could not JPEG-encode the frame; check the OpenCV install.")
        out = np.ascontiguousarray(cv2.imdecode(encoded, cv2.IMREAD_COLOR)[..., ::-1])
    return out


# -- the --perturb text --------------------------------------------------------------------------------------------
#: degradation name in --perturb -> the CameraPerturbation fields it sets, in the order a canonical text lists them
DEGRADATIONS: dict[str, tuple[str, ...]] = {
    "brightness": ("brightness",), "contrast": ("contrast",), "white_balance": ("white_balance",),
    "blur": ("blur_sigma_px",), "jpeg": ("jpeg_quality",), "noise": ("pixel_noise_std",),
    "pose": ("pose_jitter_m", "pose_jitter_rad")}
#: what a VALUE of each degradation looks like, for the error sentence
_VALUE_FORMS = {"brightness": "a fraction such as 0.3", "contrast": "a fraction such as 0.2",
                "white_balance": "a shift such as 0.1", "blur": "a sigma range in px such as 0.5-1.5",
                "jpeg": "a quality range such as 30-90", "noise": "a sigma in 0-255 units such as 8",
                "pose": "offset m / rotation rad such as 0.01/0.02"}
_NUMBER = r"\d+(?:\.\d*)?|\.\d+"


@dataclass(frozen=True)
class Perturb:
    """A parsed ``--perturb`` text: ``name`` its canonical spelling (``none``, ``camera`` for the standard level,
    ``camera:strong``, ``brightness:0.3,noise:8``, what reports record), ``level`` the level name when it is a
    whole level (else None) and ``camera`` the degradations (None for ``none``)."""

    name: str
    level: str | None
    camera: CameraPerturbation | None

    @property
    def folder(self) -> str:
        """The name as a folder name (``camera``, ``camera-strong``, ``brightness-0.3_noise-8``)."""
        return re.sub(r"[^A-Za-z0-9._-]", "-", self.name.replace(",", "_"))

    def header(self, prefix: str = "") -> dict:
        """What a report header records: the level name and every value (nothing for ``none``)."""
        if self.camera is None:
            return {}
        return {f"{prefix}perturb_level": self.level, f"{prefix}camera_perturbation": self.camera.values()}


NO_PERTURB = Perturb("none", None, None)


def _fmt(value: float) -> str:
    return f"{value:g}"


def _range(low: float, high: float) -> str:
    return _fmt(low) if low == high else f"{_fmt(low)}-{_fmt(high)}"


def _degradation(name: str, value: str, text: str, levels: dict[str, CameraPerturbation]) -> tuple[dict, str]:
    """The fields one ``NAME:VALUE`` item sets and its canonical text."""
    fields = DEGRADATIONS[name]
    if value in levels:
        level = levels[value]
        return {f: getattr(level, f) for f in fields}, f"{name}:{value}"
    numbers = r"(?:%s)" % _NUMBER
    bad = UsageError(f"--perturb {text}: {name} takes a level name ({', '.join(levels)}) or "
                     f"{_VALUE_FORMS[name]}, got {value!r}.")
    if name in ("blur", "jpeg"):
        m = re.fullmatch(rf"({numbers})(?:-({numbers}))?", value)
        if not m:
            raise bad
        low, high = float(m.group(1)), float(m.group(2) or m.group(1))
        if name == "jpeg":
            if not (low.is_integer() and high.is_integer()):
                raise UsageError(f"--perturb {text}: jpeg qualities are whole numbers 1-100, got {value!r}.")
            return {"jpeg_quality": [int(low), int(high)]}, f"jpeg:{_range(int(low), int(high))}"
        return {"blur_sigma_px": [low, high]}, f"blur:{_range(low, high)}"
    if name == "pose":
        m = re.fullmatch(rf"({numbers})/({numbers})", value)
        if not m:
            raise bad
        offset_m, rotation_rad = float(m.group(1)), float(m.group(2))
        return ({"pose_jitter_m": offset_m, "pose_jitter_rad": rotation_rad},
                f"pose:{_fmt(offset_m)}/{_fmt(rotation_rad)}")
    if not re.fullmatch(numbers, value):
        raise bad
    return {fields[0]: float(value)}, f"{name}:{_fmt(float(value))}"


def parse_perturb(text: str, path: Path | str | None = None) -> Perturb:
    """The ``--perturb`` text as a :class:`Perturb` (levels from ``path``, default the shipped file); a text that
    names no level or degradation, or a value out of its bounds, is a UsageError saying what is accepted."""
    text = text.strip()
    if text == "none":
        return NO_PERTURB
    levels = load_levels(path)
    head, colon, rest = text.partition(":")
    if head == "camera":
        level = rest if colon else DEFAULT_LEVEL
        camera = load_level(level, path)
        return Perturb("camera" if level == DEFAULT_LEVEL else f"camera:{level}", level, camera)
    values, names, seen = {}, {}, set()
    for item in text.split(","):
        name, colon, value = item.strip().partition(":")
        if name not in DEGRADATIONS or not colon:
            raise UsageError(f"--perturb {text}: {item.strip()!r} is not none, camera, camera:LEVEL "
                             f"({', '.join(levels)}) or NAME:VALUE with NAME one of {', '.join(DEGRADATIONS)}; "
                             f"see docs/results.md, camera perturbations.")
        if name in seen:
            raise UsageError(f"--perturb {text}: {name} is given twice; give each degradation once.")
        seen.add(name)
        fields, names[name] = _degradation(name, value.strip(), text, levels)
        values.update(fields)
    camera = parse(CameraPerturbation, values, what=f"--perturb {text}",
                   hint="give a value inside the bounds of docs/schemas/perturbations.schema.json", error=UsageError)
    canonical = ",".join(names[n] for n in DEGRADATIONS if n in names)
    return Perturb(canonical, None, camera)


def perturb_folder(live: Perturb, goal: Perturb) -> str | None:
    """The results subfolder of a run perturbed so (None: unperturbed): ``camera``, ``camera-strong``,
    ``camera-strong_goal-camera``, ``goal-camera-mild``."""
    parts = ([live.folder] if live.camera is not None else []) + ([f"goal-{goal.folder}"] if goal.camera else [])
    return "_".join(parts) or None


__all__ = ["CameraPerturbation", "PhotometricDraw", "PerturbationsFile", "Perturb", "NO_PERTURB", "DEGRADATIONS",
           "load_levels", "load_level", "draw_photometric", "degrade", "parse_perturb", "perturb_folder"]
