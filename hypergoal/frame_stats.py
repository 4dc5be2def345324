"""Statistics of camera frames: one definition of each, shared by the exporter (which records them in the bundle's
manifest) and the runtime's camera health monitor (which measures the live camera with them). Numpy + OpenCV.

Every statistic is of one (H, W, 3) uint8 HWC RGB frame at the camera's resolution (before any crop or resize):

- ``channel_mean`` (3,): mean of each colour channel [0-255 units];
- ``channel_std`` (3,): spread (standard deviation) of each colour channel [0-255 units];
- ``sharpness``: variance of the Laplacian (3x3 kernel 0 1 0 / 1 -4 1 / 0 1 0) of the grey image (ITU-R 601
  luma, OpenCV's RGB2GRAY), divided by the squared mean grey level, so that a change of exposure gain leaves it
  alone [dimensionless]; blur lowers it, pixel noise raises it, a black frame has 0;
- ``saturated_fraction``: share of grey pixels at or above :data:`SATURATED_GREY` [0-1];

and of two consecutive frames: ``frame_change``, the mean absolute difference of their bytes [0-255 units].

:func:`summarise` turns the statistics of many frames (training or held-out frames) into the manifest's ``camera``
section: the range seen (the 1st-99th percentile of each statistic over the frames), the range accepted (the range
seen widened by the photometric augmentation the model was trained with, :func:`widen`: partly measured on the
frames rendered at the augmentation's ends, :func:`augmentation_extremes`), and the frame-to-frame
change typical of that camera.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable, Iterator, Sequence

import cv2
import numpy as np

__all__ = ["CHANNELS", "FrameMeter", "SATURATED_GREY", "STATISTICS", "augmentation_extremes", "blur_sigma_at_camera",
           "frame_change", "summarise", "widen"]

#: colour channel names, in the frame's channel order
CHANNELS = ("red", "green", "blue")
#: a grey value at or above this counts as saturated (blown out) [0-255 units]
SATURATED_GREY = 250
#: the grey image's weights of red, green and blue (ITU-R 601, as OpenCV's RGB2GRAY)
GREY_WEIGHTS = (0.299, 0.587, 0.114)
#: the statistics of one frame, in the order of :meth:`FrameMeter.measure`'s vector, and their widths
STATISTICS = (("channel_mean", 3), ("channel_std", 3), ("sharpness", 1), ("saturated_fraction", 1))
#: the percentiles of each statistic over the frames that make the range seen
RANGE_PERCENTILES = (1.0, 99.0)
_WIDTH = sum(n for _, n in STATISTICS)


class FrameMeter:
    """Measures frames of one size without allocating a frame-sized array per call (the grey image, its
    Laplacian and the saturation mask live in buffers made on the first frame, or again when the size changes)."""

    def __init__(self) -> None:
        self._shape: tuple[int, ...] | None = None
        self._grey = self._laplacian = self._mask = np.zeros((0, 0))

    def _buffers(self, shape: tuple[int, ...]) -> None:
        if shape != self._shape:
            self._grey = np.empty(shape[:2], np.uint8)
            self._mask = np.empty(shape[:2], np.uint8)
            self._laplacian = np.empty(shape[:2], np.float32)
            self._shape = shape

    def measure(self, image: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The statistics of ``image`` (H, W, 3) uint8 RGB as one float64 vector (8,): channel_mean (3),
        channel_std (3), sharpness, saturated_fraction (see the module docstring); written into ``out`` when
        given."""
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"a frame must be (H, W, 3) uint8 RGB, got {image.shape} {image.dtype}")
        self._buffers(image.shape)
        out = np.empty(_WIDTH) if out is None else out
        mean, std = cv2.meanStdDev(image)
        out[0:3], out[3:6] = mean[:, 0], std[:, 0]
        cv2.cvtColor(image, cv2.COLOR_RGB2GRAY, dst=self._grey)
        cv2.Laplacian(self._grey, cv2.CV_32F, dst=self._laplacian, ksize=1)
        grey_mean = cv2.mean(self._grey)[0]
        laplacian_var = float(cv2.meanStdDev(self._laplacian)[1][0, 0]) ** 2
        out[6] = laplacian_var / grey_mean ** 2 if grey_mean > 0 else 0.0
        cv2.threshold(self._grey, SATURATED_GREY - 1, 1, cv2.THRESH_BINARY, dst=self._mask)
        out[7] = cv2.countNonZero(self._mask) / self._mask.size
        return out


def frame_change(previous: np.ndarray, image: np.ndarray) -> float:
    """Mean absolute difference of two frames' bytes [0-255 units]; 0 for identical frames."""
    return float(cv2.norm(previous, image, cv2.NORM_L1)) / image.size


def frame_digest(image: np.ndarray) -> int:
    """CRC-32 of the frame's bytes: two frames with the same digest are, in practice, the same bytes."""
    return zlib.crc32(np.ascontiguousarray(image).data)


def _ranges(values: np.ndarray) -> dict:
    """Per statistic, the range seen: {name: {low, high}} from the frames' statistics ``values`` (N, 8)."""
    lo, hi = np.percentile(values, RANGE_PERCENTILES, axis=0)
    ranges, k = {}, 0
    for name, width in STATISTICS:
        low, high = lo[k:k + width], hi[k:k + width]
        ranges[name] = ({"low": [float(v) for v in low], "high": [float(v) for v in high]} if width > 1
                        else {"low": float(low[0]), "high": float(high[0])})
        k += width
    return ranges


def widen(seen: dict, *, brightness: float = 0.0, pixel_noise_std: float = 0.0, extremes: dict | None = None
          ) -> dict:
    """The range accepted: the range ``seen`` (as :func:`summarise` writes it) widened by the training
    augmentation. ``extremes``, when given, is the range of the same frames rendered at the ends of the
    augmentation's contrast, white balance and blur (:func:`augmentation_extremes`): measured, not a formula, as
    what those do to the channel means (contrast is about the frame's mean, white balance moves the grey level) and
    to the sharpness depends on the scene; the range starts as the union of the two. Then, in their own terms: a
    gain drawn from 1 +- ``brightness`` scales every channel's means and spreads by that factor (the sharpness,
    normalised by the mean, stays); Gaussian pixel noise of ``pixel_noise_std`` adds its variance to each
    channel's spread and 20 x the grey image's noise variance (the Laplacian kernel's squared weights sum to 20),
    over the darkest grey level accepted squared, to the sharpness. Means stay within 0-255; the saturated
    fraction is not widened."""
    if extremes is not None:
        seen = _union(seen, extremes)
    gain_lo, gain_hi = 1.0 - brightness, 1.0 + brightness
    grey_noise_var = pixel_noise_std ** 2 * float(np.sum(np.square(GREY_WEIGHTS)))
    mean, std, sharp = seen["channel_mean"], seen["channel_std"], seen["sharpness"]
    mean_low = [v * gain_lo for v in mean["low"]]
    grey_low = max(float(np.dot(GREY_WEIGHTS, mean_low)), 1.0)
    return {
        "channel_mean": {"low": mean_low, "high": [min(v * gain_hi, 255.0) for v in mean["high"]]},
        "channel_std": {"low": [v * gain_lo for v in std["low"]],
                        "high": [float(np.hypot(v * gain_hi, pixel_noise_std)) for v in std["high"]]},
        "sharpness": {"low": sharp["low"], "high": sharp["high"] + 20.0 * grey_noise_var / grey_low ** 2},
        "saturated_fraction": dict(seen["saturated_fraction"]),
    }


def _union(a: dict, b: dict) -> dict:
    """The smallest range holding the ranges ``a`` and ``b`` (as :func:`_ranges` writes them), per statistic."""
    out = {}
    for name, width in STATISTICS:
        low = np.minimum(a[name]["low"], b[name]["low"])
        high = np.maximum(a[name]["high"], b[name]["high"])
        out[name] = ({"low": [float(v) for v in low], "high": [float(v) for v in high]} if width > 1
                     else {"low": float(low), "high": float(high)})
    return out


def augmentation_extremes(frames: Sequence[np.ndarray], *, contrast: float = 0.0, white_balance: float = 0.0,
                          blur_sigma_camera_px: float = 0.0) -> Iterator[np.ndarray]:
    """The ``frames`` (each (H, W, 3) uint8 RGB) rendered at every corner of the training's contrast (spread about
    the frame's mean x 1 +- c), white balance (red gain 1 + w, blue 1 - w, w = +- W) and blur (none, or a Gaussian
    of ``blur_sigma_camera_px`` at this resolution with replicated edges, as the trainer's), in the trainer's order,
    one frame at a time; an amount at 0 has the one corner "off"; nothing when all three are off. The range of
    their statistics is what :func:`widen` takes as ``extremes``."""
    factors = [1.0 - contrast, 1.0 + contrast] if contrast > 0 else [1.0]
    shifts = [-white_balance, white_balance] if white_balance > 0 else [0.0]
    sigmas = [0.0, blur_sigma_camera_px] if blur_sigma_camera_px > 0 else [0.0]
    corners = [(f, w, s) for f in factors for w in shifts for s in sigmas if (f, w, s) != (1.0, 0.0, 0.0)]
    for frame in frames:
        image = frame.astype(np.float32)
        for factor, shift, sigma in corners:
            x = (image - image.mean()) * np.float32(factor) + image.mean()
            x *= np.array([1.0 + shift, 1.0, 1.0 - shift], np.float32)
            if sigma > 0:
                x = cv2.GaussianBlur(x, (0, 0), sigmaX=sigma, borderType=cv2.BORDER_REPLICATE)
            yield np.clip(np.rint(x), 0, 255).astype(np.uint8)


def _identical_runs(digests: Sequence[int]) -> int:
    """The longest run of consecutive frames with the same bytes, in frames (1 when no two neighbours match)."""
    longest = run = 1
    for a, b in zip(digests, digests[1:]):
        run = run + 1 if a == b else 1
        longest = max(longest, run)
    return longest


def summarise(episodes: Iterable[np.ndarray], *, source: str, brightness: float = 0.0, contrast: float = 0.0,
              pixel_noise_std: float = 0.0, white_balance: float = 0.0, blur_sigma_camera_px: float = 0.0) -> dict:
    """The manifest's ``camera`` section from ``episodes``, each a (T, H, W, 3) uint8 sequence of consecutive
    frames of one camera (a demo): the statistics of every frame, their range seen and accepted (:func:`widen`
    with the training augmentation's amounts, the contrast, white-balance and blur ends measured on these frames,
    :func:`augmentation_extremes`), and the frame-to-frame change within episodes. ``blur_sigma_camera_px`` is the
    training's largest blur sigma at this camera's resolution (its sigma at the encoder's input x camera px /
    encoder px). ``source`` says in words which frames they were. Raises ValueError with fewer than two frames in
    all."""
    meter, values, changes, runs, shape, extremes = FrameMeter(), [], [], [], None, []
    for frames in episodes:
        frames = np.asarray(frames)
        if len(frames) == 0:
            continue
        if shape is not None and frames.shape[1:] != shape:
            raise ValueError(f"the frames differ in size ({shape} and {frames.shape[1:]}); give one camera's frames")
        shape = frames.shape[1:]
        values.extend(meter.measure(frame) for frame in frames)
        changes.extend(frame_change(a, b) for a, b in zip(frames, frames[1:]))
        runs.append(_identical_runs([frame_digest(f) for f in frames]))
        extremes.extend(meter.measure(f) for f in augmentation_extremes(
            frames, contrast=contrast, white_balance=white_balance, blur_sigma_camera_px=blur_sigma_camera_px))
    if len(values) < 2 or not changes:
        raise ValueError("the camera statistics need at least two consecutive frames")
    seen = _ranges(np.asarray(values))
    changes_arr = np.asarray(changes)
    return {
        "source": source,
        "frames": len(values),
        "height_px": int(shape[0]), "width_px": int(shape[1]),
        "percentiles": list(RANGE_PERCENTILES),
        "seen": seen,
        "augmentation": {"brightness": float(brightness), "contrast": float(contrast),
                         "pixel_noise_std": float(pixel_noise_std), "white_balance": float(white_balance),
                         "blur_sigma_camera_px": float(blur_sigma_camera_px)},
        "accepted": widen(seen, brightness=brightness, pixel_noise_std=pixel_noise_std,
                          extremes=_ranges(np.asarray(extremes)) if extremes else None),
        "frame_change": {"mean_abs_median": float(np.median(changes_arr)),
                         "mean_abs_p99": float(np.percentile(changes_arr, 99)),
                         "identical_fraction": float(np.mean(changes_arr == 0)),
                         "identical_run_max_frames": int(max(runs))},
    }


def blur_sigma_at_camera(blur_sigma_encoder_px: float, camera_side_px: int, encoder_side_px: int) -> float:
    """A blur sigma at the encoder's input [px] as the same blur at the camera's resolution [px]:
    ``blur_sigma_encoder_px`` x ``camera_side_px`` / ``encoder_side_px`` (the side the encoder's image is resized
    from, the crop's when there is one, over the side it is resized to)."""
    return float(blur_sigma_encoder_px) * camera_side_px / encoder_side_px
