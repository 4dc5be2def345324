"""Demos in the robomimic layout (DESIGN §4) loaded into RAM, normalisation statistics, and training batches.

:meth:`DemoStore.load` reads every ``data/demo_K`` of the given HDF5 files into flat per-frame arrays at the
training resolution and splits the demos into train and valid. :func:`sample_batch` and :func:`iterate_split` turn
those arrays into batches of frame indices and normalised proprioception and action chunks; the trainer gathers
images (or cached latents) itself with the returned indices. Numpy only: no torch in this module.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal, get_args

import cv2
import h5py
import numpy as np

from hypergoal.errors import HypergoalError
from hypergoal.schema import Invalid, parse, spec, to_plain
from hypergoal.training.goal_threshold import spread

ContextFrames = Literal[2]  # the policy sees frames t-1 and t (DESIGN §2: context L = 2)
CONTEXT_FRAMES: int = get_args(ContextFrames)[0]
STD_FLOOR = 1e-3  # a dimension that never moves (a gripper left open) normalises to 0 instead of dividing by 0
SPLITS = ("train", "valid")
HELD_OUT_DEMOS = 4  # validation demos whose frames a checkpoint carries for the export's parity check
HELD_OUT_FRAMES = 8  # frames of each, evenly spaced from first to last
_DEMO_NAME = re.compile(r"demo_(\d+)")


class DataError(HypergoalError):
    """A demo file or data setting is missing, unreadable or invalid (exit code 1)."""


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


@dataclass(frozen=True)
class DataConfig:
    """Which obs keys hold what, and how frames become training samples.

    A schema class: each field's limits are checked when read through :meth:`from_dict` or ``TrainConfig``
    (constructing it directly checks nothing); :meth:`check` adds the rules the limits cannot say (non-empty obs key names, a crop of at least 1x1 px).
    """

    image_key: str = spec("obs key of the RGB camera frames (T, H, W, 3) uint8", default="agentview_image")
    joint_key: str = spec("obs key of the joint positions (T, J) [rad]", default="joint_pos")
    gripper_key: str = spec("obs key of the gripper opening (T, G)", default="gripper")
    privileged_keys: tuple[str, ...] = spec(
        "obs keys of the simulator state regressed when the encoder is pretrained (e.g. positions [m], grasp flag), "
        "flattened per frame", default=("eef_pos", "object_pos", "grasp"))
    image_size_px: int = spec("side of the square training image [px]", default=64, gt=0)
    crop_px: tuple[int, ...] | None = spec(
        "[top, left, height, width] cut out of each frame before the resize [source px]; null: the whole frame",
        default=None, min_items=4, max_items=4, items_ge=0)
    context: ContextFrames = spec("frames the policy sees (t-1 and t)", default=CONTEXT_FRAMES)
    chunk: int = spec("future actions per sample", default=8, gt=0)
    final_goal_fraction: float = spec(
        "share of samples whose goal is their demo's last frame (what a goal image shows at run time: the task done, "
        "the arm home) instead of a later frame drawn uniformly; 0 draws nothing extra", default=0.0, ge=0, le=1)
    valid_fraction: float = spec("share of demos held out for validation in the files without robomimic split "
                                 "masks (or in every file when split_from_masks is false)", default=0.1, ge=0, lt=1)
    split_seed: int = spec("seed that chooses the validation demos", default=0, ge=0)
    split_from_masks: bool = spec("a file's mask/train and mask/valid decide its split", default=True)

    def check(self) -> None:
        """Rules the field limits cannot say: obs key names are non-empty; a crop is at least 1x1 px."""
        for name in ("image_key", "joint_key", "gripper_key"):
            if not getattr(self, name):
                raise Invalid(name, "must be a non-empty obs key name, got ''")
        if not all(self.privileged_keys):
            raise Invalid("privileged_keys", f"must list non-empty obs key names, got {list(self.privileged_keys)}")
        if self.crop_px is not None and min(self.crop_px[2:]) < 1:
            raise Invalid("crop_px", f"must be [top, left, height, width] with height and width at least 1 px, "
                                     f"got {list(self.crop_px)}")

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> DataConfig:
        """Build from a YAML ``data`` section; a missing key takes its default, an unknown key or invalid value
        raises one :class:`DataError` naming the key."""
        return parse(cls, dict(raw) if isinstance(raw, Mapping) else raw, what="data config",
                     hint="see the data section of config/train/default.yaml", error=DataError)

    def to_dict(self) -> dict[str, Any]:
        """Plain values (lists, not tuples) for a checkpoint; :meth:`from_dict` reads them back."""
        return to_plain(self)


@dataclass(frozen=True)
class _DemoSource:
    """One demo found by the scan: where it is and the sizes of what it holds."""

    label: str  # "file:demo_K"
    group: h5py.Group
    length: int
    action_dim: int
    proprio_dim: int
    privileged_dim: int | None  # None when one of the privileged keys is absent
    has_imitate: bool           # the demo marks frames not to imitate (a demonstrated missed grasp)


def _flat_dim(dataset: h5py.Dataset) -> int:
    return int(np.prod(dataset.shape[1:], dtype=np.int64))


def _scan_demo(label: str, group: h5py.Group, cfg: DataConfig) -> _DemoSource:
    """Check a demo's keys, shapes and dtypes from its metadata alone (no frames are read)."""
    obs = group.get("obs")
    obs = obs if isinstance(obs, h5py.Group) else {}
    obs_keys = sorted(obs.keys())
    for setting in ("image_key", "joint_key", "gripper_key"):
        key = getattr(cfg, setting)
        if not isinstance(obs.get(key), h5py.Dataset):
            raise DataError(f"demo {label} has no obs key {key!r} (it has: {', '.join(obs_keys) or 'none'}); "
                            f"set {setting} in the data config to the key the file uses.")
    actions = group.get("actions")
    if not isinstance(actions, h5py.Dataset) or actions.ndim == 0:
        raise DataError(f"demo {label} has no 'actions' array (it has: {', '.join(sorted(group.keys()))}); "
                        f"pass a demo file in the robomimic layout.")
    length = actions.shape[0]
    if length < cfg.context:
        raise DataError(f"demo {label} has {length} frame(s), fewer than the {cfg.context} of the policy's "
                        f"context; drop that demo or collect it again.")
    image = obs[cfg.image_key]
    if image.ndim != 4 or image.shape[3] != 3 or image.dtype != np.uint8:
        raise DataError(f"obs {cfg.image_key!r} of demo {label} is {image.dtype} {image.shape}, not (T, H, W, 3) "
                        f"uint8; set image_key to an RGB camera key.")
    if cfg.crop_px is not None:
        top, left, height, width = cfg.crop_px
        if top + height > image.shape[1] or left + width > image.shape[2]:
            raise DataError(f"crop_px {list(cfg.crop_px)} (top, left, height, width) reaches outside the "
                            f"{image.shape[1]}x{image.shape[2]} images of demo {label}; shrink or move the crop.")
    present = [k for k in cfg.privileged_keys if isinstance(obs.get(k), h5py.Dataset)]
    has_privileged = bool(cfg.privileged_keys) and len(present) == len(cfg.privileged_keys)
    per_frame = [cfg.image_key, cfg.joint_key, cfg.gripper_key, *present]
    for key in per_frame:
        if obs[key].ndim == 0 or obs[key].shape[0] != length:
            raise DataError(f"obs {key!r} of demo {label} has shape {obs[key].shape} but the demo has {length} "
                            f"actions; the file is inconsistent, collect it again.")
    imitate = group.get("imitate")
    has_imitate = isinstance(imitate, h5py.Dataset)
    if has_imitate and imitate.shape != (length,):
        raise DataError(f"'imitate' of demo {label} has shape {imitate.shape} but the demo has {length} actions; "
                        f"the file is inconsistent, collect it again.")
    return _DemoSource(
        label=label, group=group, length=length, action_dim=_flat_dim(actions), has_imitate=has_imitate,
        proprio_dim=_flat_dim(obs[cfg.joint_key]) + _flat_dim(obs[cfg.gripper_key]),
        privileged_dim=sum(_flat_dim(obs[k]) for k in present) if has_privileged else None)


def _scan_file(path: Path, cfg: DataConfig, stack: ExitStack) -> list[_DemoSource]:
    """Open ``path`` (kept open by ``stack``) and scan its demos, sorted numerically by K."""
    if not path.is_file():
        raise DataError(f"demo file {path} does not exist or is not a file; check the --data path.")
    try:
        file = stack.enter_context(h5py.File(path, "r"))
    except OSError as err:
        raise DataError(f"{path} is not a readable HDF5 file ({err}); pass a demo file in the robomimic layout, "
                        f"or collect it again if it was cut short.") from err
    data = file.get("data")
    if not isinstance(data, h5py.Group):
        raise DataError(f"{path} has no 'data' group (top level: {', '.join(sorted(file.keys())) or 'empty'}); "
                        f"pass a demo file in the robomimic layout.")
    names = sorted((n for n in data if _DEMO_NAME.fullmatch(n) and isinstance(data.get(n), h5py.Group)),
                   key=lambda n: int(_DEMO_NAME.fullmatch(n).group(1)))
    if not names:
        raise DataError(f"{path} holds no demos (no data/demo_K groups); collect some with hypergoal-collect.")
    return [_scan_demo(f"{path}:{name}", data[name], cfg) for name in names]


def _check_same(sources: list[_DemoSource], attribute: str, what: str) -> None:
    first = sources[0]
    for src in sources[1:]:
        if getattr(src, attribute) != getattr(first, attribute):
            raise DataError(f"demo {src.label} has {getattr(src, attribute)}-d {what} but demo {first.label} has "
                            f"{getattr(first, attribute)}-d; train only on files recorded with the same robot "
                            f"and data config.")


def _read_frames(group: h5py.Group, keys: Sequence[str], length: int) -> np.ndarray:
    """The named datasets of one demo, flattened per frame and concatenated: (T, sum of dims) float32."""
    arrays = [np.asarray(group[key][()], dtype=np.float32).reshape(length, -1) for key in keys]
    return np.concatenate(arrays, axis=1)


def preprocess_frames(frames: np.ndarray, cfg: DataConfig) -> np.ndarray:
    """The training image pipeline for frames (T, H, W, 3) uint8 -> (T, S, S, 3) uint8 (crop, area resize)."""
    out = np.empty((len(frames), cfg.image_size_px, cfg.image_size_px, 3), np.uint8)
    _resize_images(frames, cfg, out)
    return out


def _resize_images(frames: np.ndarray, cfg: DataConfig, out: np.ndarray) -> None:
    """Crop (when set) and area-resize frames (T, H, W, 3) uint8 into ``out`` (T, S, S, 3) uint8.

    When the (cropped) side is a whole multiple f of S the resize is an exact block mean, rounded half up:
    (sum of the f x f block + f*f // 2) // (f*f) -- what cv2's INTER_AREA gives at f = 2, and what the exported
    encoder graph computes, so training and the robot see identical pixels. Other sizes fall back to cv2.
    """
    if cfg.crop_px is not None:
        top, left, height, width = cfg.crop_px
        frames = frames[:, top:top + height, left:left + width]
    size = cfg.image_size_px
    height, width = frames.shape[1:3]
    if (height, width) == (size, size):
        out[:] = frames
        return
    if height == width and height % size == 0 and height // size != 2:  # at f = 2 cv2 is the same and 30x faster
        f = height // size
        chunk = 256  # frames per block, so the int32 sums stay small in memory
        for start in range(0, len(frames), chunk):
            block = frames[start:start + chunk].reshape(-1, size, f, size, f, 3).sum((2, 4), dtype=np.int32)
            out[start:start + chunk] = (block + f * f // 2) // (f * f)
        return
    for i, frame in enumerate(frames):
        out[i] = cv2.resize(np.ascontiguousarray(frame), (size, size), interpolation=cv2.INTER_AREA)


def _split_by_demo(num_demos: int, valid_fraction: float, seed: int) -> np.ndarray:
    """``is_valid`` (D,) bool: a seeded random subset of demos, never all of them, never none when D >= 2."""
    num_valid = round(valid_fraction * num_demos)
    if num_demos >= 2 and valid_fraction > 0:
        num_valid = min(max(num_valid, 1), num_demos - 1)
    else:
        num_valid = 0
    is_valid = np.zeros(num_demos, dtype=bool)
    is_valid[np.random.default_rng(seed).permutation(num_demos)[:num_valid]] = True
    return is_valid


def read_masks(file: h5py.File, path: Path) -> dict[str, list[str]]:
    """The robomimic split masks of ``file``: split ("train", "valid") -> demo names, for the masks it has.

    Refuses a mask that is not a list of names, names a demo the file does not hold, or shares a demo with the
    other split."""
    group = file.get("mask")
    if group is None:
        return {}
    if not isinstance(group, h5py.Group):
        raise DataError(f"'mask' of {path} is not a group of demo-name lists; delete it or write mask/train and "
                        f"mask/valid as robomimic does.")
    demos = file.get("data")
    held = set(demos.keys()) if isinstance(demos, h5py.Group) else set()
    masks = {}
    for split in SPLITS:
        dataset = group.get(split)
        if dataset is None:
            continue
        if not isinstance(dataset, h5py.Dataset) or dataset.ndim != 1 or dataset.dtype.kind not in "SUO":
            what = f"{dataset.dtype} {dataset.shape}" if isinstance(dataset, h5py.Dataset) else "a group"
            raise DataError(f"mask/{split} of {path} is {what}, not a list of demo names; write it as byte strings "
                            f"such as b'demo_0' (as robomimic does) or delete it.")
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in dataset[()]]
        unknown = sorted(set(names) - held)
        if unknown:
            raise DataError(f"mask/{split} of {path} names {', '.join(unknown[:3])}"
                            f"{' and more' if len(unknown) > 3 else ''}, which the file does not hold; fix the mask "
                            f"or collect the file again.")
        masks[split] = names
    both = sorted(set(masks.get("train", ())) & set(masks.get("valid", ())))
    if both:
        raise DataError(f"mask/train and mask/valid of {path} both list {', '.join(both[:3])}"
                        f"{' and more' if len(both) > 3 else ''}; a demo belongs to one split, fix the masks.")
    return masks


def _demo_name(src: _DemoSource) -> str:
    return src.group.name.rsplit("/", 1)[-1]


def _split_demos(per_file: list[list[_DemoSource]], cfg: DataConfig) -> tuple[list[_DemoSource], np.ndarray]:
    """The demos to load and their ``is_valid`` (D,) bool.

    A file with split masks (and ``split_from_masks``) is split by them: ``mask/valid`` demos validate, the others
    train, and with both masks present a demo in neither is left out, as robomimic leaves it out. The demos of the
    other files are split together by ``valid_fraction`` and ``split_seed``."""
    kept, decided = [], []  # decided: True valid, False train, None drawn by valid_fraction
    for sources in per_file:
        masks = read_masks(sources[0].group.file, Path(sources[0].group.file.filename)) \
            if cfg.split_from_masks else {}
        train, valid = set(masks.get("train", ())), set(masks.get("valid", ()))
        for src in sources:
            name = _demo_name(src)
            if not masks:
                choice = None
            elif len(masks) == 2 and name not in train | valid:
                continue  # in neither split
            else:
                choice = name in valid if "valid" in masks else name not in train
            kept.append(src)
            decided.append(choice)
    if not kept:
        raise DataError("the files' split masks leave every demo out (none is in mask/train or mask/valid); fix "
                        "the masks or set data.split_from_masks to false.")
    drawn = [i for i, d in enumerate(decided) if d is None]
    is_valid = np.array([bool(d) for d in decided], dtype=bool)
    is_valid[drawn] = _split_by_demo(len(drawn), cfg.valid_fraction, cfg.split_seed)
    return kept, is_valid


def _has_rewards(src: _DemoSource) -> bool:
    """Whether the demo stores a ``rewards`` value per frame (1 where the task is done)."""
    rewards = src.group.get("rewards")
    return isinstance(rewards, h5py.Dataset) and rewards.shape in ((src.length,), (src.length, 1))


def file_task(path: Path | str) -> str | None:
    """The simulated task a demo file was collected on (its ``env_args``), or None when the file does not say or
    cannot be read (the demo store reports what is wrong with it)."""
    try:
        with h5py.File(path, "r") as file:
            task = _env_kwargs(file).get("task")
    except (OSError, ValueError):
        return None
    return task if isinstance(task, str) else None


def _env_kwargs(file: h5py.File) -> dict[str, Any]:
    """``env_kwargs`` of ``data.attrs["env_args"]`` (task, difficulty, control_hz, image_size, ...), {} without."""
    try:
        env = json.loads(file["data"].attrs["env_args"]).get("env_kwargs", {})
    except (KeyError, ValueError, TypeError, AttributeError):
        return {}
    return env if isinstance(env, dict) else {}


def _held_out_picks(sources: list[_DemoSource], is_valid: np.ndarray) -> dict[int, np.ndarray]:
    """Demo index -> frame offsets (K,) of the validation frames a checkpoint carries (see :class:`HeldOutFrames`)."""
    return {int(i): np.unique(np.linspace(0, sources[i].length - 1, HELD_OUT_FRAMES).round().astype(np.int64))
            for i in spread(list(np.flatnonzero(is_valid)), HELD_OUT_DEMOS)}


@dataclass(frozen=True, eq=False)
class HeldOutFrames:
    """A few frames of one validation demo as the camera gave them, kept so that a checkpoint can carry them to
    the export's parity check: ``demo`` index into the store's demos, ``frames`` (K,) int64 offsets into that demo,
    ``images`` (K, H, W, 3) uint8 at the source resolution."""

    demo: int
    frames: np.ndarray
    images: np.ndarray


@dataclass(eq=False)
class DemoStore:
    """Every frame of every demo, concatenated in load order (N frames, D demos).

    images (N, S, S, 3) uint8 RGB at the training resolution; proprio (N, J+G) float32 = joint positions [rad]
    then gripper; actions (N, A) float32 as stored (7 joint targets [rad] + gripper command for our arm);
    privileged (N, P) float32 or None; demo_start, demo_length (D,) int64 frame offsets and counts;
    demo_names "file:demo_K"; is_valid (D,) bool, the validation split; imitate (N,) bool, False for the frames of
    a demonstrated missed grasp (the file's ``imitate``; all True when it has none): they are never a sample's
    current frame, only its context; frame_demo (N,) int64 demo of each frame; success (N,) bool, the task done
    (the files' ``rewards``), or None when a demo has none; env_kwargs, the env metadata of each file;
    held_out_frames, a few source-resolution frames of validation demos (empty without images or validation demos).
    ``files`` and the file part of each demo name are absolute paths.
    """

    cfg: DataConfig
    files: list[str]
    images: np.ndarray
    proprio: np.ndarray
    actions: np.ndarray
    privileged: np.ndarray | None
    demo_start: np.ndarray
    demo_length: np.ndarray
    demo_names: list[str]
    is_valid: np.ndarray
    imitate: np.ndarray
    success: np.ndarray | None = None
    env_kwargs: list[dict[str, Any]] = field(default_factory=list)
    held_out_frames: list[HeldOutFrames] = field(default_factory=list)
    frame_demo: np.ndarray = field(init=False)
    _split_frames: dict[str, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.frame_demo = np.repeat(np.arange(self.num_demos, dtype=np.int64), self.demo_length)
        self.is_valid.flags.writeable = False
        frame_valid = self.is_valid[self.frame_demo]
        self._split_frames = {"train": np.flatnonzero(~frame_valid & self.imitate),
                              "valid": np.flatnonzero(frame_valid & self.imitate)}

    @classmethod
    def load(cls, paths: Sequence[str | Path], cfg: DataConfig, *, with_images: bool = True) -> DemoStore:
        """Read every demo of every file (files in the given order, demos by K), one demo at a time.

        Only the target-resolution images are kept: peak memory is the store plus one demo at source resolution.
        ``with_images=False`` reads everything but the images (``images`` then has shape (N, 0, 0, 3)), for what
        learns from the simulator's state alone. Paths are resolved, so the store names its files from anywhere.
        """
        if not paths:
            raise DataError("no demo files were given; pass at least one with --data.")
        paths = [Path(path).resolve() for path in paths]
        with ExitStack() as stack:
            scanned = [_scan_file(path, cfg, stack) for path in paths]
            env_kwargs = [_env_kwargs(demos[0].group.file) for demos in scanned]
            sources, is_valid = _split_demos(scanned, cfg)
            _check_same(sources, "action_dim", "actions")
            _check_same(sources, "proprio_dim", f"proprioception ({cfg.joint_key} + {cfg.gripper_key})")
            has_privileged = all(src.privileged_dim is not None for src in sources)
            if has_privileged:
                _check_same(sources, "privileged_dim", f"privileged state ({', '.join(cfg.privileged_keys)})")
            lengths = np.array([src.length for src in sources], dtype=np.int64)
            starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
            total, size = int(lengths.sum()), cfg.image_size_px if with_images else 0
            images = np.empty((total, size, size, 3), dtype=np.uint8)
            proprio = np.empty((total, sources[0].proprio_dim), dtype=np.float32)
            actions = np.empty((total, sources[0].action_dim), dtype=np.float32)
            privileged = np.empty((total, sources[0].privileged_dim), dtype=np.float32) if has_privileged else None
            imitate = np.ones(total, dtype=bool)
            has_success = all(_has_rewards(src) for src in sources)
            success = np.zeros(total, dtype=bool) if has_success else None
            picks = _held_out_picks(sources, is_valid) if with_images else {}
            held_out = []
            for index, (src, start) in enumerate(zip(sources, starts)):
                frames = slice(start, start + src.length)
                try:
                    obs = src.group["obs"]
                    if with_images:
                        source_images = obs[cfg.image_key][()]
                        _resize_images(source_images, cfg, images[frames])
                        if index in picks:
                            held_out.append(HeldOutFrames(index, picks[index], source_images[picks[index]]))
                    if success is not None:
                        success[frames] = np.asarray(src.group["rewards"][()]).reshape(src.length) > 0.5
                    proprio[frames] = _read_frames(obs, (cfg.joint_key, cfg.gripper_key), src.length)
                    actions[frames] = _read_frames(src.group, ("actions",), src.length)
                    if src.has_imitate:
                        imitate[frames] = src.group["imitate"][()] > 0
                    if privileged is not None:
                        privileged[frames] = _read_frames(obs, cfg.privileged_keys, src.length)
                except OSError as err:
                    raise DataError(f"cannot read demo {src.label} ({err}); the file is damaged, "
                                    f"collect it again.") from err
                for name, array in (("proprioception", proprio), ("actions", actions), ("privileged", privileged)):
                    if array is not None and not np.isfinite(array[frames]).all():
                        raise DataError(f"demo {src.label} has non-finite {name} (NaN or inf); drop that demo "
                                        f"or collect it again.")
        return cls(cfg=cfg, files=[str(p) for p in paths], images=images, proprio=proprio, actions=actions,
                   privileged=privileged, demo_start=starts, demo_length=lengths,
                   demo_names=[src.label for src in sources], imitate=imitate, is_valid=is_valid, success=success,
                   env_kwargs=env_kwargs, held_out_frames=held_out)

    @property
    def num_frames(self) -> int:
        return len(self.actions)

    @property
    def num_demos(self) -> int:
        return len(self.demo_length)

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """(S, S, 3) of one training image."""
        return self.images.shape[1:]

    @property
    def action_dim(self) -> int:
        return self.actions.shape[1]

    @property
    def proprio_dim(self) -> int:
        return self.proprio.shape[1]

    @property
    def privileged_dim(self) -> int:
        """P, or 0 when the demos carry no privileged state (self-supervised path)."""
        return 0 if self.privileged is None else self.privileged.shape[1]

    def split_frames(self, split: str) -> np.ndarray:
        """Global indices (F,) int64 of every imitated frame of the ``split`` ("train" or "valid") demos, in
        order."""
        if split not in SPLITS:
            raise DataError(f"unknown data split {split!r}; the splits are: {', '.join(SPLITS)}.")
        return self._split_frames[split]

    def summary(self) -> dict[str, Any]:
        """Plain-type description of the training data for a checkpoint."""
        return {"files": list(self.files), "demos": self.num_demos, "frames": self.num_frames,
                "frames_not_imitated": int((~self.imitate).sum()),
                "train_demos": int((~self.is_valid).sum()), "valid_demos": int(self.is_valid.sum()),
                "image_size_px": self.cfg.image_size_px,
                "crop_px": None if self.cfg.crop_px is None else list(self.cfg.crop_px),
                "valid_demo_names": [n for n, v in zip(self.demo_names, self.is_valid) if v],
                "env_kwargs": [dict(env) for env in self.env_kwargs]}


@dataclass(frozen=True, eq=False)
class NormStats:
    """Per-dimension mean and std of actions (A,) and proprioception (J+G,), float32, from the train split."""

    action_mean: np.ndarray
    action_std: np.ndarray
    proprio_mean: np.ndarray
    proprio_std: np.ndarray

    def __post_init__(self) -> None:
        for mean, std in (("action_mean", "action_std"), ("proprio_mean", "proprio_std")):
            m, s = getattr(self, mean), getattr(self, std)
            if m.ndim != 1 or m.shape != s.shape or m.size == 0:
                raise DataError(f"normalisation statistics {mean} and {std} must be vectors of the same length, got "
                                f"shapes {m.shape} and {s.shape}; retrain to get valid statistics.")
            if not (np.isfinite(m).all() and np.isfinite(s).all()):
                raise DataError(f"normalisation statistics {mean}/{std} hold NaN or inf; retrain to get valid "
                                f"statistics.")
            if not (s > 0).all():
                raise DataError(f"normalisation statistics {std} must be positive, got {s.tolist()}; retrain to "
                                f"get valid statistics.")

    @classmethod
    def from_store(cls, store: DemoStore) -> NormStats:
        """Mean and std (floored at STD_FLOOR) over the frames of the train demos only."""
        train = store.split_frames("train")

        def moments(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            values = values[train].astype(np.float64)
            std = np.maximum(values.std(axis=0), STD_FLOOR)
            return values.mean(axis=0).astype(np.float32), std.astype(np.float32)

        action_mean, action_std = moments(store.actions)
        proprio_mean, proprio_std = moments(store.proprio)
        return cls(action_mean, action_std, proprio_mean, proprio_std)

    def to_dict(self) -> dict[str, list[float]]:
        """Plain lists for a checkpoint."""
        return {f.name: getattr(self, f.name).tolist() for f in fields(self)}

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> NormStats:
        """Read back :meth:`to_dict`; refuses missing, non-finite or non-positive-std values."""
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in raw]
        if missing:
            raise DataError(f"normalisation statistics lack {', '.join(missing)}; the checkpoint is incomplete, "
                            f"retrain it.")
        try:
            arrays = {n: np.asarray(raw[n], dtype=np.float32) for n in names}
        except (TypeError, ValueError) as err:
            raise DataError(f"normalisation statistics must be lists of numbers ({err}); retrain to get valid "
                            f"statistics.") from err
        return cls(**arrays)

    def normalize_actions(self, actions: np.ndarray) -> np.ndarray:
        """(..., A) as stored → (..., A) zero-mean, unit-std float32."""
        return ((actions - self.action_mean) / self.action_std).astype(np.float32)

    def denormalize_actions(self, actions: np.ndarray) -> np.ndarray:
        """(..., A) normalised → (..., A) in the stored units (joint targets [rad], gripper command)."""
        return (actions * self.action_std + self.action_mean).astype(np.float32)

    def normalize_proprio(self, proprio: np.ndarray) -> np.ndarray:
        """(..., J+G) joint positions [rad] + gripper → (..., J+G) zero-mean, unit-std float32."""
        return ((proprio - self.proprio_mean) / self.proprio_std).astype(np.float32)


def _gather(store: DemoStore, stats: NormStats, t: np.ndarray, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The batch dict for current frames ``t`` (B,) global indices; see :func:`sample_batch`."""
    demo = store.frame_demo[t]
    start = store.demo_start[demo]
    last = start + store.demo_length[demo] - 1
    idx_prev = np.maximum(t - 1, start)
    idx_next = np.minimum(t + 1, last)
    steps = np.minimum(t[:, None] + np.arange(store.cfg.chunk), last[:, None])
    goal = rng.integers(idx_next, last + 1)  # uniform over t+1..last; t itself only at the last frame
    if store.cfg.final_goal_fraction > 0:
        goal = np.where(rng.random(t.shape[0]) < store.cfg.final_goal_fraction, last, goal)
    batch = {
        "idx_prev": idx_prev, "idx_cur": t, "idx_next": idx_next, "idx_goal": goal,
        "proprio_prev": stats.normalize_proprio(store.proprio[idx_prev]),
        "proprio_cur": stats.normalize_proprio(store.proprio[t]),
        "actions": stats.normalize_actions(store.actions[steps]),
    }
    if store.privileged is not None:
        batch["privileged"] = store.privileged[t]
    return batch


def _check_batch_size(batch_size: int) -> None:
    if not _is_int(batch_size) or batch_size < 1:
        raise DataError(f"batch size must be a positive integer, got {batch_size!r}.")


def _nonempty_split(store: DemoStore, split: str) -> np.ndarray:
    frames = store.split_frames(split)
    if frames.size == 0:
        raise DataError(f"the {split} split has no demos ({store.num_demos} demo(s), valid_fraction "
                        f"{store.cfg.valid_fraction}); use more demos or check store.is_valid before asking for it.")
    return frames


def sample_batch(store: DemoStore, stats: NormStats, split: str, batch_size: int,
                 rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Draw ``batch_size`` (B) frames t uniformly over all frames of the split's demos.

    Returns int64 global frame indices (B,): ``idx_prev`` t-1 (t at a demo's first frame), ``idx_cur`` t,
    ``idx_next`` t+1 (t at its last frame), ``idx_goal`` uniform over the later frames t+1..last of the same demo
    (t at its last frame), or that demo's last frame for a ``final_goal_fraction`` share of the samples; float32
    ``proprio_prev``, ``proprio_cur`` (B, J+G) normalised; ``actions`` (B, chunk, A) normalised actions
    t..t+chunk-1, padded with the demo's last action past its end; and ``privileged`` (B, P) of frame t, only when
    the store has privileged state.
    """
    _check_batch_size(batch_size)
    frames = _nonempty_split(store, split)
    return _gather(store, stats, frames[rng.integers(0, frames.size, batch_size)], rng)


def iterate_split(store: DemoStore, stats: NormStats, split: str, batch_size: int,
                  rng: np.random.Generator) -> Iterator[dict[str, np.ndarray]]:
    """One epoch: every frame of the split exactly once, shuffled, in batches of :func:`sample_batch`'s format
    (the last batch may be smaller). Goals are drawn afresh each epoch."""
    _check_batch_size(batch_size)
    frames = rng.permutation(_nonempty_split(store, split))

    def batches() -> Iterator[dict[str, np.ndarray]]:
        for begin in range(0, frames.size, batch_size):
            yield _gather(store, stats, frames[begin:begin + batch_size], rng)

    return batches()
