"""The bundle manifest (``manifest.yaml``): one typed schema that hypergoal-export writes and the runtime reads.

A bundle is a flat folder of ONNX graphs, ``manifest.yaml`` and the digest list ``SHA256SUMS`` that covers them all
(optionally signed: ``hypergoal.digests``). :func:`read_manifest` checks the digests (and the signature) before it
reads a byte of the manifest, then validates every field against :class:`ManifestDoc`: finite numbers in range,
statistics with spread > 0, vector lengths that fit the arm, graph files inside the bundle, and the goal threshold
epsilon below the latent distances recorded with it (see :class:`GoalSpec`). ``docs/bundle.md`` describes every
field; ``docs/schemas/manifest.schema.json`` is the same schema for other languages. Numpy + PyYAML only.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from hypergoal.config import IMAGE_SIDE_MAX_PX, MAX_RATE_HZ
from hypergoal.digests import DIGESTS_NAME, FILE_NAME_PATTERN, BundleError, seal, sha256_file, verify_folder
from hypergoal.schema import Invalid, parse, spec
from hypergoal.theta import ThetaLayout

__all__ = ["BundleError", "Manifest", "ManifestDoc", "read_manifest", "sha256_file", "write_manifest"]

FORMAT = "hypergoal-bundle"
FORMAT_VERSION = 2
MANIFEST_NAME = "manifest.yaml"
MANIFEST_MAX_BYTES = 1 << 20
#: weight exp(-decay * age) of older action-chunk predictions for the same tick (temporal ensembling, ACT-style)
DEFAULT_ENSEMBLE_DECAY = 0.1
#: the latent distance must stay below epsilon this many consecutive ticks before the goal counts as reached
DEFAULT_GOAL_HOLD_TICKS = 3

#: which graphs each variant ships; ``conditioning`` says when the target MLP's weights theta are computed. The full
#: variant's ``policy`` graph holds the hypernetwork and the target MLP it generates (theta never leaves the graph)
VARIANT_GRAPHS = {
    "full": ("encoder", "proprio", "policy"),
    "goal": ("encoder", "proprio", "hypernet_goal"),
    "hyperzero": ("encoder", "proprio", "hypernet_goal"),
    "gcbc": ("encoder", "proprio", "policy"),
}
#: the graphs earlier exports of a variant ship, still read and run: the full variant's ``hypernet`` gives theta
#: (B, P) and the runtime runs the target MLP in numpy
EARLIER_VARIANT_GRAPHS = {"full": ("encoder", "proprio", "hypernet")}
CONDITIONING = {"full": "per_step", "goal": "per_goal", "hyperzero": "per_goal", "gcbc": "none"}
#: the input and output names each graph role has (the runtime binds them by name)
GRAPH_IO = {
    "encoder": (("image",), ("latent",)),
    "proprio": (("proprio_norm",), ("proprio_embed",)),
    "hypernet": (("latent_current", "latent_goal"), ("theta",)),
    "hypernet_goal": (("latent_goal",), ("theta",)),
    "policy": (("latent_prev", "latent_current", "latent_goal", "proprio_embed_prev", "proprio_embed"),
               ("action_norm",)),
}
_NAME = r"[A-Za-z_][A-Za-z0-9_.:-]{0,63}"
_UPGRADE = "re-export the bundle with hypergoal-export"


@dataclass(frozen=True)
class TensorSpec:
    """One graph input or output: its shape (a name such as ``batch`` for a free axis) and element type."""

    shape: tuple[int | str, ...] = spec("dimensions; text names a free axis", max_items=8)
    dtype: Literal["uint8", "float32", "float16", "int64"] = spec("element type")


@dataclass(frozen=True)
class GraphSpec:
    """One ONNX graph of the bundle."""

    file: str = spec("file name inside the bundle folder (no folders)", pattern=FILE_NAME_PATTERN + r"\.onnx")
    inputs: dict[str, TensorSpec] = spec("input name -> tensor", pattern=_NAME, min_items=1, max_items=16)
    outputs: dict[str, TensorSpec] = spec("output name -> tensor", pattern=_NAME, min_items=1, max_items=16)
    int8: bool = spec("weights quantised to int8 (dynamic quantisation)")
    fp16_weights: bool = spec("weights stored as float16, computed in float32")


@dataclass(frozen=True)
class CheckpointRef:
    """The checkpoint the bundle was exported from."""

    EXTRA_KEYS = True
    file: str = spec("checkpoint file name")
    sha256: str = spec("sha256 of the checkpoint", pattern="[0-9a-f]{64}")
    seed: int | None = spec("training seed", default=None)
    progress: Any = spec("training progress when saved (stage, epoch, step)", default=None)


@dataclass(frozen=True)
class TrainingSummary:
    """What the model was trained on."""

    EXTRA_KEYS = True
    tasks: tuple[str, ...] = spec("task names", default=())
    difficulties: tuple[str, ...] = spec("difficulty names", default=())
    demos: int | None = spec("demonstrations", default=None, ge=0)
    frames: int | None = spec("frames", default=None, ge=0)


@dataclass(frozen=True)
class ImageSpec:
    """The camera image the encoder takes and how it preprocesses it."""

    height_px: int = spec("image height [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    width_px: int = spec("image width [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    channels: Literal[3] = spec("colour channels")
    dtype: Literal["uint8"] = spec("pixel type")
    layout: Literal["HWC RGB"] = spec("axis order and channel order")
    crop_px: tuple[int, int, int, int] | None = spec("(top, left, height, width) crop before resizing [px]")
    size_px: int = spec("side of the square image the encoder sees after resizing [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    resize: str = spec("resizing method")
    scale: str = spec("pixel scaling")


@dataclass(frozen=True)
class ProprioSpec:
    """Proprioception (joint positions [rad] + gripper opening) and its normalisation."""

    dim: int = spec("values: joints + gripper", ge=2, le=65)
    names: tuple[str, ...] = spec("one name per value")
    mean: tuple[float, ...] = spec("normalisation mean per value")
    std: tuple[float, ...] = spec("normalisation spread per value (> 0)", items_gt=0)
    embed_dim: int = spec("width of the proprioception embedding", ge=1, le=4096)

    def check(self) -> None:
        for key in ("names", "mean", "std"):
            if len(getattr(self, key)) != self.dim:
                raise Invalid(key, f"must hold dim = {self.dim} values, got {len(getattr(self, key))}")


@dataclass(frozen=True)
class ActionSpec:
    """The action: joint targets [rad] + gripper opening [0, 1], a chunk of ``chunk`` of them per tick."""

    dim: int = spec("values per action: joints + gripper", ge=2, le=65)
    chunk: int = spec("actions predicted per tick (temporal ensembling blends them)", ge=1, le=256)
    names: tuple[str, ...] = spec("one name per value")
    units: str = spec("units, for people")
    mean: tuple[float, ...] = spec("normalisation mean per value")
    std: tuple[float, ...] = spec("normalisation spread per value (> 0)", items_gt=0)
    ensemble_decay: float = spec("weight exp(-decay * age) of older chunk predictions", ge=0, le=10)

    def check(self) -> None:
        for key in ("names", "mean", "std"):
            if len(getattr(self, key)) != self.dim:
                raise Invalid(key, f"must hold dim = {self.dim} values, got {len(getattr(self, key))}")


@dataclass(frozen=True)
class ThetaSpec:
    """The layout of theta, the target MLP's parameter vector (``hypergoal.theta``)."""

    dims: tuple[int, ...] = spec("layer widths (in, hidden..., out)", min_items=2, max_items=16, items_gt=0)
    activation: Literal["silu"] = spec("activation of the hidden layers (the last layer is linear)")
    size: int = spec("length of theta", ge=1)
    layers: tuple[dict[str, int], ...] = spec("per layer: in, out, weight_offset, bias_offset (follow from dims)")

    def check(self) -> None:
        expected = ThetaLayout(self.dims).to_dict()
        if self.size != expected["size"]:
            raise Invalid("size", f"must be {expected['size']} for dims {list(self.dims)}, got {self.size}")
        if [dict(layer) for layer in self.layers] != expected["layers"]:
            raise Invalid("layers", f"must be {expected['layers']} for dims {list(self.dims)}")


@dataclass(frozen=True)
class Calibration:
    """How epsilon was calibrated on held-out demos (``export/calibrate.py``); distances are latent distances."""

    EXTRA_KEYS = True
    epsilon: float = spec("the calibrated threshold", gt=0)
    non_goal_distance_median: float = spec("median distance of frames where the task is not done", gt=0)
    goal_distance_median: float | None = spec("median distance of goal frames", default=None, ge=0)
    accuracy: float | None = spec("frame-level accuracy", default=None, ge=0, le=1)
    recall: float | None = spec("frame-level recall", default=None, ge=0, le=1)
    specificity: float | None = spec("frame-level specificity", default=None, ge=0, le=1)
    balanced_accuracy: float | None = spec("mean of recall and specificity", default=None, ge=0, le=1)
    positives: int | None = spec("goal frames", default=None, ge=0)
    negatives: int | None = spec("non-goal frames", default=None, ge=0)
    demos: int | None = spec("held-out demos", default=None, ge=0)


@dataclass(frozen=True)
class GoalSpec:
    """Goal detection: done when the latent distance d(z_t, z_goal) < epsilon for ``hold_ticks`` ticks in a row.

    epsilon's upper bound: below ``calibration.non_goal_distance_median`` when calibrated (at that distance half the
    frames where the task is not done would already count as the goal), else below ``latent_distance_max``, an upper
    bound on the distance between any two latents (at or above it every frame counts as the goal).
    """

    epsilon: float | None = spec("threshold on the latent distance; null turns goal detection off", gt=0)
    metric: Literal["euclidean"] = spec("distance")
    hold_ticks: int = spec("consecutive ticks below epsilon before the goal counts as reached", ge=1, le=10_000)
    epsilon_source: str | None = spec("where epsilon came from (held-out demos, --epsilon)", default=None)
    calibration: Calibration | None = spec("the calibration report", default=None)
    latent_distance_max: float | None = spec("upper bound on the distance between two latents (the exporter: "
                                             "2 sqrt(latent_dim) max|gain| of the encoder's final LayerNorm)",
                                             default=None, gt=0)

    def check(self) -> None:
        if self.epsilon is None:
            return
        if self.calibration is not None:
            bound, name = self.calibration.non_goal_distance_median, "calibration.non_goal_distance_median"
        elif self.latent_distance_max is not None:
            bound, name = self.latent_distance_max, "latent_distance_max"
        else:
            raise Invalid("epsilon", "has nothing to be checked against (no calibration, no latent_distance_max)")
        if not self.epsilon < bound:
            raise Invalid("epsilon", f"must be below {name} = {bound:.4g} (above it most frames count as the goal), "
                                     f"got {self.epsilon:.4g}")


@dataclass(frozen=True)
class RobotSpec:
    """The arm the bundle was exported for (its robot description)."""

    name: str = spec("robot description name")
    joint_names: tuple[str, ...] = spec("joint names in command order", min_items=1, max_items=64)
    joint_lower_rad: tuple[float, ...] = spec("lower joint limits [rad]")
    joint_upper_rad: tuple[float, ...] = spec("upper joint limits [rad]")
    joint_velocity_max_rad_s: tuple[float, ...] = spec("joint velocity limits [rad/s]", items_gt=0)
    gripper_range: tuple[float, float] = spec("gripper command range (opening fraction)")

    def check(self) -> None:
        n = len(self.joint_names)
        for key in ("joint_lower_rad", "joint_upper_rad", "joint_velocity_max_rad_s"):
            if len(getattr(self, key)) != n:
                raise Invalid(key, f"must hold one value per joint ({n}), got {len(getattr(self, key))}")
        for name, lo, hi in zip(self.joint_names, self.joint_lower_rad, self.joint_upper_rad):
            if not lo < hi:
                raise Invalid("joint_lower_rad", f"must be below joint_upper_rad for {name!r}, got {lo} >= {hi}")
        lo, hi = self.gripper_range
        if not 0 <= lo < hi <= 1:
            raise Invalid("gripper_range", f"must be (low, high) with 0 <= low < high <= 1, got {[lo, hi]}")


@dataclass(frozen=True)
class ControlSpec:
    """The control loop the policy was trained for."""

    rate_hz: float = spec("control rate [Hz]; the arm must run at least this fast", gt=0, le=MAX_RATE_HZ)


@dataclass(frozen=True)
class ChannelRange:
    """A range of one per-channel frame statistic: ``low`` and ``high`` per colour channel (red, green, blue)."""

    low: tuple[float, ...] = spec("lower end per channel", min_items=3, max_items=3, items_ge=0)
    high: tuple[float, ...] = spec("upper end per channel", min_items=3, max_items=3, items_ge=0)

    def check(self) -> None:
        if any(not lo <= hi for lo, hi in zip(self.low, self.high)):
            raise Invalid("low", f"must not exceed high in any channel, got {list(self.low)} > {list(self.high)}")


@dataclass(frozen=True)
class ValueRange:
    """A range of one frame statistic."""

    low: float = spec("lower end", ge=0)
    high: float = spec("upper end", ge=0)

    def check(self) -> None:
        if not self.low <= self.high:
            raise Invalid("low", f"must not exceed high, got {self.low:.4g} > {self.high:.4g}")


@dataclass(frozen=True)
class FrameStatRanges:
    """Ranges of the frame statistics of ``hypergoal.frame_stats`` (each frame at the camera's resolution)."""

    channel_mean: ChannelRange = spec("mean of each channel [0-255 units]")
    channel_std: ChannelRange = spec("spread (standard deviation) of each channel [0-255 units]; low > 0")
    sharpness: ValueRange = spec("variance of the Laplacian of the grey image over the squared mean grey level "
                                 "[dimensionless]; low > 0")
    saturated_fraction: ValueRange = spec("share of grey pixels >= 250 [0-1]")

    def check(self) -> None:
        if any(v > 255 for v in (*self.channel_mean.low, *self.channel_mean.high)):
            raise Invalid("channel_mean", "must lie within 0-255")
        if not min(self.channel_std.low) > 0:
            raise Invalid("channel_std", f"must have a positive low in every channel (a frame with no spread is "
                                         f"blank), got {list(self.channel_std.low)}")
        if not self.sharpness.low > 0:
            raise Invalid("sharpness", f"must have a positive low, got {self.sharpness.low}")
        if self.saturated_fraction.high > 1:
            raise Invalid("saturated_fraction", f"must have a high of at most 1, got {self.saturated_fraction.high}")


@dataclass(frozen=True)
class CameraAugmentation:
    """The photometric augmentation of the training frames the accepted range was widened by."""

    brightness: float = spec("image gain drawn from 1 +- this", ge=0, lt=1)
    contrast: float = spec("contrast around the mean drawn from 1 +- this", ge=0, lt=1)
    pixel_noise_std: float = spec("Gaussian pixel noise [0-255 units]", ge=0, lt=255)
    white_balance: float = spec("warm/cool shift w drawn from +- this: red gain 1 + w, blue gain 1 - w", default=0.0,
                                ge=0, lt=1)
    blur_sigma_camera_px: float = spec("largest Gaussian blur sigma at the camera's resolution [px] (the training's "
                                       "at the encoder's input x camera px / encoder px)", default=0.0, ge=0)


@dataclass(frozen=True)
class FrameChange:
    """How consecutive frames of the camera the statistics came from differ."""

    mean_abs_median: float = spec("median of the mean absolute difference of consecutive frames [0-255 units]", ge=0)
    mean_abs_p99: float = spec("99th percentile of the same [0-255 units]", ge=0)
    identical_fraction: float = spec("share of consecutive frames with the same bytes", ge=0, le=1)
    identical_run_max_frames: int = spec("longest run of frames with the same bytes [frames]", ge=1)


@dataclass(frozen=True)
class CameraStats:
    """Statistics of the frames the model was trained on (``hypergoal.frame_stats``), which the runtime's camera
    health monitor compares the live camera with: the range seen (the ``percentiles`` of each statistic over
    ``frames`` frames) and the range accepted (the range seen widened by the training's photometric
    ``augmentation``)."""

    source: str = spec("which frames the statistics came from, in words")
    frames: int = spec("frames measured", ge=2)
    height_px: int = spec("frame height [px] (the camera's resolution)", ge=1, le=IMAGE_SIDE_MAX_PX)
    width_px: int = spec("frame width [px]", ge=1, le=IMAGE_SIDE_MAX_PX)
    percentiles: tuple[float, ...] = spec("the percentiles of each statistic that make the range seen",
                                          min_items=2, max_items=2, items_ge=0)
    seen: FrameStatRanges = spec("range of each statistic over the frames")
    augmentation: CameraAugmentation = spec("the training augmentation the accepted range allows for")
    accepted: FrameStatRanges = spec("the range seen widened by the augmentation")
    frame_change: FrameChange = spec("frame-to-frame change of that camera")

    def check(self) -> None:
        lo, hi = self.percentiles
        if not 0 <= lo < hi <= 100:
            raise Invalid("percentiles", f"must be (low, high) with 0 <= low < high <= 100, got {[lo, hi]}")


@dataclass(frozen=True)
class ManifestDoc:
    """``manifest.yaml`` of a hypergoal bundle."""

    format: Literal["hypergoal-bundle"] = spec("always hypergoal-bundle")
    format_version: int = spec("bundle format version this runtime reads", ge=FORMAT_VERSION, le=FORMAT_VERSION)
    variant: Literal["full", "goal", "hyperzero", "gcbc"] = spec("model variant")
    conditioning: Literal["per_step", "per_goal", "none"] = spec("when theta is computed (follows the variant)")
    opset: int = spec("ONNX opset", ge=7, le=100)
    exporter: str = spec("torch ONNX exporter used")
    created_utc: str = spec("export time, ISO 8601")
    checkpoint: CheckpointRef = spec("the source checkpoint")
    training: TrainingSummary = spec("what the model was trained on")
    graphs: dict[str, GraphSpec] = spec("role -> graph; the roles follow the variant", pattern=_NAME, max_items=8)
    image: ImageSpec = spec("camera image and preprocessing")
    latent_dim: int = spec("width of the encoder's latent z", ge=1, le=4096)
    proprio: ProprioSpec = spec("proprioception and its normalisation")
    action: ActionSpec = spec("actions and their normalisation")
    policy_input: tuple[str, ...] = spec("the target MLP's input, in order")
    theta: ThetaSpec | None = spec("theta layout; null for gcbc")
    goal: GoalSpec = spec("goal detection")
    robot: RobotSpec = spec("the arm the bundle was exported for")
    control: ControlSpec = spec("control loop")
    parity: Any = spec("export parity report (torch vs onnxruntime)", default=None)
    camera: CameraStats | None = spec("statistics of the training frames for the camera health monitor; absent in "
                                      "bundles exported before it", default=None)

    def check(self) -> None:
        if self.conditioning != CONDITIONING[self.variant]:
            raise Invalid("conditioning", f"must be {CONDITIONING[self.variant]} for the {self.variant} variant, got "
                                          f"{self.conditioning}")
        roles = VARIANT_GRAPHS[self.variant]
        if set(self.graphs) not in (set(roles), set(EARLIER_VARIANT_GRAPHS.get(self.variant, roles))):
            raise Invalid("graphs", f"must be exactly {', '.join(roles)} for the {self.variant} variant, got "
                                    f"{', '.join(self.graphs) or 'none'}")
        for role, graph in self.graphs.items():
            inputs, outputs = GRAPH_IO[role]
            if set(graph.inputs) != set(inputs) or set(graph.outputs) != set(outputs):
                raise Invalid(f"graphs.{role}", f"must take {', '.join(inputs)} and give {', '.join(outputs)}")
        if len({g.file for g in self.graphs.values()}) != len(self.graphs):
            raise Invalid("graphs", "must name a different file for each graph")
        joints = len(self.robot.joint_names)
        for key, section in (("proprio", self.proprio), ("action", self.action)):
            if section.dim != joints + 1:
                raise Invalid(f"{key}.dim", f"must be {joints + 1} (the {joints} joints + gripper), got {section.dim}")
        if (self.theta is None) != (self.conditioning == "none"):
            raise Invalid("theta", "must be given exactly when the variant computes theta (all but gcbc)")
        if self.theta is not None:
            width = 2 * self.latent_dim + 2 * self.proprio.embed_dim
            if self.theta.dims[0] != width or self.theta.dims[-1] != self.action.chunk * self.action.dim:
                raise Invalid("theta.dims", f"must start at {width} (2 latents + 2 embeddings) and end at "
                                            f"{self.action.chunk * self.action.dim} (chunk x action), got "
                                            f"{list(self.theta.dims)}")


@dataclass(frozen=True)
class Manifest:
    """A verified manifest: ``doc`` the typed document, ``raw`` the same as plain YAML values, ``folder`` where the
    bundle lies. Vectors come as float32 arrays through :meth:`vector`."""

    doc: ManifestDoc
    raw: dict[str, Any]
    folder: Path
    #: file name -> sha256 of the verified digest list (None when read with ``verify=False``): whoever opens a
    #: bundle file checks the bytes it reads against this, so a file swapped after the check is never used
    digests: dict[str, str] | None = None

    @property
    def variant(self) -> str:
        return self.doc.variant

    @property
    def conditioning(self) -> str:
        return self.doc.conditioning

    def graph_path(self, role: str) -> Path:
        return self.folder / self.doc.graphs[role].file

    @property
    def theta_layout(self) -> ThetaLayout | None:
        return None if self.doc.theta is None else ThetaLayout(self.doc.theta.dims)

    def vector(self, section: str, key: str) -> np.ndarray:
        return np.asarray(getattr(getattr(self.doc, section), key), dtype=np.float32)

    @property
    def latent_dim(self) -> int:
        return self.doc.latent_dim

    @property
    def chunk(self) -> int:
        return self.doc.action.chunk

    @property
    def action_dim(self) -> int:
        return self.doc.action.dim

    @property
    def image_shape(self) -> tuple[int, int, int]:
        return self.doc.image.height_px, self.doc.image.width_px, 3

    @property
    def epsilon(self) -> float | None:
        return self.doc.goal.epsilon

    @property
    def control_hz(self) -> float:
        return self.doc.control.rate_hz


#: the bundle's joint limits and the arm's may differ by this much (rounding in files and on the wire) [rad]
JOINT_LIMIT_TOLERANCE_RAD = 1e-4


@dataclass(frozen=True)
class ArmInfo:
    """The part of an arm's ``ctl/info`` reply (docs/protocol.md) a bundle is checked against at connect."""

    EXTRA_KEYS = True
    joint_names: tuple[str, ...] = spec("joint names in command order", min_items=1, max_items=64)
    joint_lower_rad: tuple[float, ...] = spec("lower joint limits [rad]")
    joint_upper_rad: tuple[float, ...] = spec("upper joint limits [rad]")
    control_hz: float = spec("the rate the arm applies commands at [Hz]", gt=0, le=10_000)


def check_arm_fits(doc: ManifestDoc, joint_names, lower_rad, upper_rad, where: str) -> None:
    """Refuse an arm (described as ``where``) whose joints or joint limits differ from those the bundle was exported
    for: a deployment must not silently disagree with training."""
    names = tuple(doc.robot.joint_names)
    if tuple(joint_names) != names:
        raise BundleError(f"the bundle drives the joints {list(names)} but {where} has {list(joint_names)}; use a "
                          f"bundle exported for this arm.")
    for name, lo, hi, arm_lo, arm_hi in zip(names, doc.robot.joint_lower_rad, doc.robot.joint_upper_rad,
                                            lower_rad, upper_rad):
        if abs(lo - arm_lo) > JOINT_LIMIT_TOLERANCE_RAD or abs(hi - arm_hi) > JOINT_LIMIT_TOLERANCE_RAD:
            raise BundleError(f"the bundle's {name!r} range [{lo:.4f}, {hi:.4f}] rad is not the one {where} gives "
                              f"([{float(arm_lo):.4f}, {float(arm_hi):.4f}] rad); export the bundle for this arm's "
                              f"robot description (hypergoal-export --robot NAME).")


def check_arm_info(doc: ManifestDoc, info: Any, rate_hz: float) -> None:
    """Check the bundle against the arm's own ``ctl/info``: the same joints and joint limits, and an arm that runs
    at least as fast as ``rate_hz``, the rate the runtime will command it at."""
    arm = parse(ArmInfo, info, what="the arm's ctl/info reply", hint="check the arm's software against "
                "docs/protocol.md", error=BundleError)
    lengths = {len(arm.joint_names), len(arm.joint_lower_rad), len(arm.joint_upper_rad)}
    if len(lengths) != 1:
        raise BundleError("the arm's ctl/info reply gives joint names and limits of different lengths; check the "
                          "arm's software against docs/protocol.md.")
    check_arm_fits(doc, arm.joint_names, arm.joint_lower_rad, arm.joint_upper_rad, "the arm's ctl/info")
    if rate_hz > arm.control_hz * (1 + 1e-9):
        raise BundleError(f"this run would command the arm at {rate_hz:g} Hz but the arm runs at {arm.control_hz:g} Hz "
                          f"(ctl/info); pass --rate-hz {arm.control_hz:g} or less, or run the arm faster.")


def _check_format(raw: Any, where: str) -> None:
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise BundleError(f"{where} is not a hypergoal bundle manifest; give the folder hypergoal-export wrote.")
    if raw.get("format_version") != FORMAT_VERSION:
        raise BundleError(f"{where} has bundle format version {raw.get('format_version')!r}, this runtime reads "
                          f"version {FORMAT_VERSION}; re-export the model with this hypergoal (or upgrade a version 1 "
                          f"bundle with python -m hypergoal.export.upgrade DIR).")


def validate_manifest(raw: Any, where: str, hint: str = _UPGRADE) -> ManifestDoc:
    """``raw`` (a parsed manifest.yaml) as a :class:`ManifestDoc`, or a BundleError naming the first bad field."""
    _check_format(raw, where)
    return parse(ManifestDoc, raw, what=where, hint=hint, error=BundleError)


def write_manifest(folder: Path, content: dict[str, Any], *, sign_key: Path | None = None) -> Path:
    """Validate ``content`` (format and version are added) against :class:`ManifestDoc`, write ``manifest.yaml`` and
    seal the folder: ``SHA256SUMS`` over every file, signed with ``sign_key`` when given."""
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION, **content}
    validate_manifest(doc, "the manifest being written", "give values inside these limits (--epsilon, the robot "
                      "description, the checkpoint's statistics)")
    path = Path(folder) / MANIFEST_NAME
    path.write_text(yaml.safe_dump(doc, sort_keys=False, width=120))
    seal(Path(folder), sign_key)
    return path


def _load_yaml(path: Path, sha256: str | None = None) -> Any:
    """The parsed YAML of ``path``; with ``sha256``, of bytes read once and checked against it first."""
    with open(path, "rb") as f:
        data = f.read(MANIFEST_MAX_BYTES + 1)
    if len(data) > MANIFEST_MAX_BYTES:
        raise BundleError(f"{path} is larger than {MANIFEST_MAX_BYTES >> 20} MiB, far more than a manifest; "
                          f"{_UPGRADE}.")
    if sha256 is not None and hashlib.sha256(data).hexdigest() != sha256:
        raise BundleError(f"{path} does not match the sha256 in {DIGESTS_NAME} (changed while it was being read); "
                          f"copy the bundle again or re-export it.")
    try:
        return yaml.safe_load(data.decode("utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise BundleError(f"{path} is not readable YAML ({type(err).__name__}); {_UPGRADE}.") from None
    except RecursionError:
        raise BundleError(f"{path} nests too deeply to be a manifest; {_UPGRADE}.") from None


def read_manifest(folder: Path | str, *, verify: bool = True, trusted_key: Path | str | None = None) -> Manifest:
    """Verify the bundle in ``folder`` and parse its manifest.

    With ``verify`` (the default) the digest list must name exactly the folder's files with their sha256, and with
    ``trusted_key`` (a PEM Ed25519 public key) its signature must verify; only then is the manifest read and
    validated. ``verify=False`` skips the digests (for tools that inspect a bundle being built). Raises
    :class:`BundleError` with one sentence naming what is wrong.
    """
    folder = Path(folder)
    path = folder / MANIFEST_NAME
    if not folder.is_dir():
        raise BundleError(f"no bundle folder at {folder}; give the folder hypergoal-export wrote.")
    if path.is_symlink() or not path.is_file():
        raise BundleError(f"{folder} has no {MANIFEST_NAME}; give the folder hypergoal-export wrote.")
    digests = None
    if verify or trusted_key is not None:
        if not (folder / DIGESTS_NAME).is_file():  # say what the folder is: another file, or a version-1 bundle
            _check_format(_load_yaml(path), str(path))
        digests = verify_folder(folder, None if trusted_key is None else Path(trusted_key))
        if MANIFEST_NAME not in digests:
            raise BundleError(f"the digest list of {folder} does not cover {MANIFEST_NAME}; {_UPGRADE}.")
    raw = _load_yaml(path, None if digests is None else digests[MANIFEST_NAME])  # parses the bytes it checked
    doc = validate_manifest(raw, str(path))
    for role, graph in doc.graphs.items():
        file = folder / graph.file
        if file.is_symlink() or not file.is_file():
            raise BundleError(f"the bundle {folder} lacks its {role} graph {graph.file}; copy the whole folder or "
                              f"{_UPGRADE}.")
    return Manifest(doc, raw, folder, digests)
