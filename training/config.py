"""TrainConfig: everything ``hypergoal-train`` reads from ``config/train/*.yaml``, validated, frozen."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Mapping

from hypergoal.config import config_path, load_yaml
from hypergoal.errors import ConfigError
from hypergoal.training.data import DataConfig
from hypergoal.training.models.config import ModelConfig


def _section(cls, raw: Mapping[str, Any] | None, name: str):
    raw = dict(raw or {})
    known = {f.name for f in fields(cls)}
    unknown = set(raw) - known
    if unknown:
        raise ConfigError(f"unknown {name} settings {sorted(unknown)}; settings are: {', '.join(sorted(known))}.")
    try:
        return cls(**raw)
    except TypeError as err:
        raise ConfigError(f"invalid {name} settings ({err}).") from err


@dataclass(frozen=True)
class OptimConfig:
    """Adam with cosine decay per stage; ``grad_clip`` is the max global gradient norm. ``compile_hypernet``
    compiles HyPoGen's refinement block with ``torch.compile`` (about 20 s once per process; the policy-stage step
    is then about 1.25x faster at batch 256 on 2 cores, ``bench/bench_train.py --compile``)."""

    lr: float = 5e-4
    batch_size: int = 256
    grad_clip: float = 1.0
    compile_hypernet: bool = False

    def __post_init__(self) -> None:
        if not (self.lr > 0 and self.batch_size > 0 and self.grad_clip > 0):
            raise ConfigError("optim settings lr, batch_size and grad_clip must be positive.")
        if not isinstance(self.compile_hypernet, bool):
            raise ConfigError(f"optim setting compile_hypernet must be true or false, got {self.compile_hypernet!r}.")


@dataclass(frozen=True)
class LossConfig:
    """Weights of L_pred, L_dist (margin beta) and the privileged-state regression of encoder pretraining."""

    lambda_pred: float = 1.0
    lambda_dist: float = 1.0
    dist_margin: float = 0.0
    lambda_privileged: float = 1.0
    shaping_fraction: float = 0.25  # share of each pretraining batch that also encodes next and goal frames
    # weight of each privileged dimension in its regression (P,), in data.privileged_keys order, flattened (for
    # pick_place: hand xyz, cube xyz, plate_a xyz, plate_b xyz, grasp); None weighs all alike
    privileged_weights: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if min(self.lambda_pred, self.lambda_dist, self.dist_margin, self.lambda_privileged) < 0:
            raise ConfigError("loss weights and the distance margin must be >= 0.")
        if not 0 < self.shaping_fraction <= 1:
            raise ConfigError("losses.shaping_fraction must be in (0, 1].")
        weights = self.privileged_weights
        if weights is not None:
            if not isinstance(weights, (list, tuple)) or not weights or not all(
                    isinstance(w, (int, float)) and not isinstance(w, bool) and w >= 0 for w in weights):
                raise ConfigError(f"losses.privileged_weights must be null or a list of numbers >= 0, one per "
                                  f"privileged dimension, got {weights!r}.")
            object.__setattr__(self, "privileged_weights", tuple(float(w) for w in weights))

    def to_dict(self) -> dict[str, Any]:
        """Plain values (a list, not a tuple, of privileged_weights) for a checkpoint."""
        values = vars(self).copy()
        if self.privileged_weights is not None:
            values["privileged_weights"] = list(self.privileged_weights)
        return values


@dataclass(frozen=True)
class StageConfig:
    """Epochs of (a) encoder pretraining, (b) policy on cached latents, (c) end-to-end fine-tuning."""

    pretrain_epochs: int = 8
    policy_epochs: int = 60
    finetune_epochs: int = 0

    def __post_init__(self) -> None:
        if min(self.pretrain_epochs, self.policy_epochs, self.finetune_epochs) < 0:
            raise ConfigError("stage epochs must be >= 0.")


@dataclass(frozen=True)
class TrainConfig:
    data: DataConfig
    model: ModelConfig
    optim: OptimConfig
    losses: LossConfig
    stages: StageConfig
    augment_pad_px: int = 4
    augment_brightness: float = 0.0       # image gain drawn per frame from 1 +- this (stages that see images)
    augment_pixel_noise_std: float = 0.0  # Gaussian pixel noise [0-255 units]
    threads: int = 2
    val_batches: int = 8

    def __post_init__(self) -> None:
        if not (0 <= self.augment_brightness < 1 and 0 <= self.augment_pixel_noise_std < 255):
            raise ConfigError(f"augment_brightness must be in [0, 1) and augment_pixel_noise_std in [0, 255), got "
                              f"{self.augment_brightness} and {self.augment_pixel_noise_std}.")

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> "TrainConfig":
        sections = {"data", "model", "optim", "losses", "stages"}
        scalars = {"augment_pad_px", "threads", "val_batches"}
        floats = {"augment_brightness", "augment_pixel_noise_std"}
        unknown = set(raw) - sections - scalars - floats
        if unknown:
            raise ConfigError(f"unknown training settings {sorted(unknown)}; "
                              f"settings are: {', '.join(sorted(sections | scalars | floats))}.")
        return cls(data=DataConfig.from_dict(raw.get("data") or {}),
                   model=ModelConfig.from_dict(raw.get("model") or {}),
                   optim=_section(OptimConfig, raw.get("optim"), "optim"),
                   losses=_section(LossConfig, raw.get("losses"), "losses"),
                   stages=_section(StageConfig, raw.get("stages"), "stages"),
                   **{k: int(raw[k]) for k in scalars if k in raw},
                   **{k: float(raw[k]) for k in floats if k in raw})

    def to_dict(self) -> dict[str, Any]:
        return {"data": self.data.to_dict(), "model": self.model.to_dict(),
                "optim": vars(self.optim).copy(), "losses": self.losses.to_dict(),
                "stages": vars(self.stages).copy(), "augment_pad_px": self.augment_pad_px,
                "augment_brightness": self.augment_brightness,
                "augment_pixel_noise_std": self.augment_pixel_noise_std,
                "threads": self.threads, "val_batches": self.val_batches}

    def with_overrides(self, *, variant: str | None = None, policy_epochs: int | None = None) -> "TrainConfig":
        cfg = self
        if variant is not None:
            cfg = replace(cfg, model=ModelConfig.from_dict({**cfg.model.to_dict(), "variant": variant}))
        if policy_epochs is not None:
            cfg = replace(cfg, stages=replace(cfg.stages, policy_epochs=policy_epochs))
        return cfg


def load_train_config(path: Path | str | None = None) -> TrainConfig:
    """Load ``config/train/default.yaml`` or ``path``."""
    return TrainConfig.from_dict(load_yaml(path or config_path("train/default.yaml")))
