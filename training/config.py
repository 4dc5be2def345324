"""TrainConfig: everything ``hypergoal-train`` reads from ``config/train/*.yaml``, validated, frozen."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from hypergoal.config import config_path, load_yaml
from hypergoal.errors import ConfigError
from hypergoal.schema import parse, spec, to_plain
from hypergoal.training.data import DataConfig
from hypergoal.training.models.config import ModelConfig

#: the largest augment_blur_sigma_px [px at the encoder's input]: its kernel (6 sigma + 1 taps) stays under 64 px
AUGMENT_BLUR_SIGMA_MAX_PX = 10.0
#: what ``extends`` may name: a file of the same folder
EXTENDS_PATTERN = r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*\.yaml$"


@dataclass(frozen=True)
class OptimConfig:
    """Adam with cosine decay per stage; ``grad_clip`` is the max global gradient norm. ``compile_hypernet``
    compiles HyPoGen's refinement block with ``torch.compile`` (about 20 s once per process; the policy-stage step
    is then about 1.25x faster at batch 256 on 2 cores, ``bench/bench_train.py --compile``)."""

    lr: float = spec("Adam learning rate at the start of each stage", default=5e-4, gt=0)
    batch_size: int = spec("samples per optimiser step", default=256, gt=0)
    grad_clip: float = spec("largest global gradient norm", default=1.0, gt=0)
    compile_hypernet: bool = spec("compile the hypernetwork's refinement block with torch.compile", default=False)


@dataclass(frozen=True)
class LossConfig:
    """Weights of L_pred, L_dist (margin beta), the privileged-state regression and the view consistency term of
    encoder pretraining."""

    lambda_pred: float = spec("weight of the action prediction loss L_pred", default=1.0, ge=0)
    lambda_dist: float = spec("weight of the latent distance loss L_dist", default=1.0, ge=0)
    dist_margin: float = spec("margin beta of L_dist", default=0.0, ge=0)
    lambda_privileged: float = spec("weight of the privileged-state regression of encoder pretraining",
                                    default=1.0, ge=0)
    shaping_fraction: float = spec("share of each pretraining batch that also encodes next and goal frames",
                                   default=0.25, gt=0, le=1)
    consistency_weight: float = spec(
        "weight of the view consistency term of encoder pretraining: two independent augmentations (shift, "
        "photometric, noise) of the same frame map to nearby latents, relative to the distance between different "
        "frames (training/losses.py consistency_loss); 0 is off", default=0.0, ge=0)
    privileged_weights: tuple[float, ...] | None = spec(
        "weight of each privileged dimension in its regression, in data.privileged_keys order, flattened (for "
        "pick_place: hand xyz, cube xyz, plate_a xyz, plate_b xyz, grasp); null weighs all alike",
        default=None, min_items=1, items_ge=0)

    def to_dict(self) -> dict[str, Any]:
        """Plain values (a list, not a tuple, of privileged_weights) for a checkpoint."""
        return to_plain(self)


@dataclass(frozen=True)
class StageConfig:
    """Epochs of (a) encoder pretraining, (b) policy on cached latents, (c) end-to-end fine-tuning."""

    pretrain_epochs: int = spec("epochs of encoder pretraining", default=8, ge=0)
    policy_epochs: int = spec("epochs of the policy on cached latents", default=60, ge=0)
    finetune_epochs: int = spec("epochs of end-to-end fine-tuning", default=0, ge=0)


@dataclass(frozen=True)
class TrainConfig:
    """A training config, ``config/train/*.yaml``: every section and setting is optional (its default below).

    The ``data`` and ``model`` sections are schema classes too (``DataConfig``, ``ModelConfig``), so the JSON
    Schema carries their limits as well."""

    extends: str | None = spec(
        "another config file of the same folder (e.g. task_chunk8_sharp_aug.yaml) whose settings this file starts "
        "from: a section or setting given here replaces that file's, a list as a whole; resolved at loading, so a "
        "checkpoint's config never carries it", default=None, pattern=EXTENDS_PATTERN)
    data: DataConfig = spec("which obs keys hold what and how frames become samples", default=DataConfig())
    model: ModelConfig = spec("the policy variant and its sizes", default=ModelConfig())
    optim: OptimConfig = spec("the optimiser", default=OptimConfig())
    losses: LossConfig = spec("loss weights", default=LossConfig())
    stages: StageConfig = spec("epochs of each training stage", default=StageConfig())
    augment_pad_px: int = spec("random-shift augmentation: pad then crop back [px]", default=4, ge=0)
    augment_brightness: float = spec("image gain drawn per frame from 1 +- this (stages that see images)",
                                     default=0.0, ge=0, lt=1)
    augment_pixel_noise_std: float = spec("Gaussian pixel noise [0-255 units]", default=0.0, ge=0, lt=255)
    augment_contrast: float = spec("spread about each frame's mean scaled by a factor drawn per frame from 1 +- "
                                   "this", default=0.0, ge=0, lt=1)
    augment_white_balance: float = spec("warm/cool shift w drawn per frame from +- this: red gain 1 + w, blue gain "
                                        "1 - w", default=0.0, ge=0, lt=1)
    augment_blur_sigma_px: float = spec("Gaussian blur sigma drawn per frame from [0, this] [px at "
                                        "data.image_size_px, the encoder's input]", default=0.0, ge=0,
                                        le=AUGMENT_BLUR_SIGMA_MAX_PX)
    threads: int = spec("torch intra-op threads", default=2, gt=0)
    val_batches: int = spec("validation batches per epoch", default=8, ge=0)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], what: str = "training config") -> "TrainConfig":
        """Build from a YAML mapping (a config file or a checkpoint's ``config``); a missing section or setting takes
        its default, anything else wrong raises one :class:`ConfigError` naming the key."""
        return parse(cls, dict(raw) if isinstance(raw, Mapping) else raw, what=what,
                     hint="see the shipped config/train/default.yaml", error=ConfigError)

    def to_dict(self) -> dict[str, Any]:
        """Plain values (lists, not tuples) for a checkpoint; :meth:`from_dict` reads them back."""
        return to_plain(self)

    def with_overrides(self, *, variant: str | None = None, policy_epochs: int | None = None) -> "TrainConfig":
        """This config with ``hypergoal-train --variant/--epochs`` applied, checked like the file."""
        raw = self.to_dict()
        if variant is not None:
            raw["model"]["variant"] = variant
        if policy_epochs is not None:
            raw["stages"]["policy_epochs"] = policy_epochs
        return TrainConfig.from_dict(raw, what="the training config with the command-line settings")


def load_train_config(path: Path | str | None = None) -> TrainConfig:
    """Load ``config/train/default.yaml`` or ``path``, with the chain of files its ``extends`` names merged under
    it (a setting in a file replaces the one of the file it extends)."""
    path = Path(path or config_path("train/default.yaml"))
    return TrainConfig.from_dict(_resolved(path, ()), what=f"config file {path}")


def task_recipe(task: str) -> Path | None:
    """``config/train/<task>.yaml``, the recipe ``hypergoal-train`` uses for a task's demos when no ``--config`` is
    given, or None when the task has none (then ``default.yaml``)."""
    path = Path(config_path(f"train/{task}.yaml"))
    return path if path.is_file() else None


def _resolved(path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    """The YAML mapping of ``path`` merged over the file it ``extends`` (recursively); ``extends`` removed."""
    if path.resolve() in chain:
        raise ConfigError(f"config file {path} extends itself through {' -> '.join(p.name for p in chain)}; "
                          "remove one of the extends keys.")
    raw = load_yaml(path)
    if not isinstance(raw, Mapping) or not isinstance(raw.get("extends"), str):
        return raw  # anything malformed is reported by TrainConfig.from_dict, naming the key
    raw = dict(raw)
    name = raw.pop("extends")
    if not re.fullmatch(EXTENDS_PATTERN, name):
        raise ConfigError(f"config file {path}: extends must match {EXTENDS_PATTERN}, a file of the same folder, "
                          f"got {name!r}.")
    base_path = path.parent / name
    if not base_path.is_file():
        raise ConfigError(f"config file {path} extends {base_path.name}, which is not in {path.parent}; "
                          "name a training config of that folder.")
    return _merged(_resolved(base_path, (*chain, path.resolve())), raw)


def _merged(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``override``'s keys on top, mappings merged key by key, any other value (a list) replaced."""
    out = dict(base) if isinstance(base, Mapping) else {}
    for key, value in override.items():
        both = isinstance(value, Mapping) and isinstance(out.get(key), Mapping)
        out[key] = _merged(out[key], value) if both else value
    return out
