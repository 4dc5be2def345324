"""ModelConfig: sizes of every part of a goal-conditioned policy, validated on load."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

from hypergoal.errors import ConfigError

VARIANTS = ("full", "goal", "gcbc", "hyperzero")


@dataclass(frozen=True)
class ModelConfig:
    """``variant``: full (theta from current and goal latents), goal (G-variant: theta from the goal latent only,
    computed once per goal), gcbc (a fixed MLP on [z, z_goal, s]), hyperzero (direct per-layer heads from the goal).

    ``latent_dim``: image latent z; ``encoder_keypoint_temperature``: None (plain spatial softmax) or the initial
    learned gain on the encoder's keypoint logits (see ConvEncoder); ``proprio_embed_dim``: encoded proprioception;
    ``policy_hidden``: hidden widths of the target MLP pi; ``cond_dim``: conditioning embedding alpha fed to the hypernetwork; ``blocks``/``width``/
    ``rank``/``probe_rank``/``step_init``: HyPoGen refinement; ``gcbc_hidden``: the GCBC MLP (sized to a comparable
    parameter count); ``hyperzero_rank``/``hyperzero_width``: its heads; ``dynamics_hidden``: the latent model Phi.
    """

    variant: str = "full"
    latent_dim: int = 64
    encoder_channels: int = 16
    encoder_keypoints: int = 32
    encoder_keypoint_temperature: float | None = None
    proprio_embed_dim: int = 16
    policy_hidden: tuple[int, ...] = (256, 256)
    cond_dim: int = 128
    blocks: int = 8
    width: int = 64
    rank: int = 4
    probe_rank: int = 4
    step_init: float = 0.01
    gcbc_hidden: tuple[int, ...] = (768, 768, 768)
    hyperzero_rank: int = 8
    hyperzero_width: int = 256
    dynamics_hidden: int = 256

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ConfigError(f"unknown variant {self.variant!r}; variants are: {', '.join(VARIANTS)}.")
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if f.name == "encoder_keypoint_temperature" and value is None:
                continue
            if f.name != "variant" and not all(isinstance(v, (int, float)) and v > 0 for v in values):
                raise ConfigError(f"model setting {f.name} must be positive, got {value!r}.")
        if len(self.policy_hidden) != 2:
            raise ConfigError("policy_hidden must list exactly two widths: the target MLP has 3 layers.")

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> "ModelConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(raw) - known
        if unknown:
            raise ConfigError(f"unknown model settings {sorted(unknown)}; settings are: {', '.join(sorted(known))}.")
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()}
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}
