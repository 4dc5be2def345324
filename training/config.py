"""TrainConfig: everything ``hypergoal-train`` reads from ``config/train/*.yaml``, validated, frozen."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from hypergoal.config import config_path, load_yaml
from hypergoal.errors import ConfigError
from hypergoal.schema import parse, spec, to_plain
from hypergoal.training.data import DataConfig
from hypergoal.training.models.config import ModelConfig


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

    data: DataConfig = spec("which obs keys hold what and how frames become samples", default=DataConfig())
    model: ModelConfig = spec("the policy variant and its sizes", default=ModelConfig())
    optim: OptimConfig = spec("the optimiser", default=OptimConfig())
    losses: LossConfig = spec("loss weights", default=LossConfig())
    stages: StageConfig = spec("epochs of each training stage", default=StageConfig())
    augment_pad_px: int = spec("random-shift augmentation: pad then crop back [px]", default=4, ge=0)
    augment_brightness: float = spec("image gain drawn per frame from 1 +- this (stages that see images)",
                                     default=0.0, ge=0, lt=1)
    augment_pixel_noise_std: float = spec("Gaussian pixel noise [0-255 units]", default=0.0, ge=0, lt=255)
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
    """Load ``config/train/default.yaml`` or ``path``."""
    path = Path(path or config_path("train/default.yaml"))
    return TrainConfig.from_dict(load_yaml(path), what=f"config file {path}")
