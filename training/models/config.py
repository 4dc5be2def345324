"""ModelConfig: sizes of every part of a goal-conditioned policy, a schema class (limits on each field)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Mapping, get_args

from hypergoal.errors import ConfigError
from hypergoal.schema import parse, spec, to_plain

Variant = Literal["full", "goal", "gcbc", "hyperzero"]
VARIANTS: tuple[str, ...] = get_args(Variant)


@dataclass(frozen=True)
class ModelConfig:
    """The policy variant and the sizes of its encoder, hypernetwork, target MLP and latent dynamics model.

    A schema class: each field's doc says what it sizes, and its limits are checked when read through
    :meth:`from_dict` or ``TrainConfig`` (constructing it directly checks nothing).
    """

    variant: Variant = spec("full: theta from current and goal latents; goal: theta from the goal latent only, once "
                            "per goal; gcbc: a fixed MLP on [z, z_goal, s]; hyperzero: per-layer heads from the goal",
                            default="full")
    latent_dim: int = spec("width of the image latent z", default=64, gt=0)
    encoder_channels: int = spec("channels of the image encoder's convolutions", default=16, gt=0)
    encoder_keypoints: int = spec("spatial-softmax keypoints of the image encoder", default=32, gt=0)
    encoder_keypoint_temperature: float | None = spec(
        "initial learned gain on the encoder's keypoint logits; null: a plain spatial softmax", default=None, gt=0)
    proprio_embed_dim: int = spec("width of the encoded proprioception", default=16, gt=0)
    policy_hidden: tuple[int, ...] = spec("the two hidden widths of the target MLP pi (it has 3 layers)",
                                          default=(256, 256), min_items=2, max_items=2, items_gt=0)
    cond_dim: int = spec("width of the conditioning embedding alpha fed to the hypernetwork", default=128, gt=0)
    blocks: int = spec("HyPoGen refinement blocks", default=8, gt=0)
    width: int = spec("hidden width of each HyPoGen refinement block", default=64, gt=0)
    rank: int = spec("rank r of each weight update A B^T HyPoGen's decoder writes", default=4, gt=0)
    probe_rank: int = spec("rank p of the probes through which each HyPoGen block reads the weights", default=4, gt=0)
    step_init: float = spec("initial step size eta_k of each HyPoGen block", default=0.01, gt=0)
    gcbc_hidden: tuple[int, ...] = spec("hidden widths of the GCBC MLP (sized to a comparable parameter count)",
                                        default=(768, 768, 768), min_items=1, items_gt=0)
    hyperzero_rank: int = spec("rank of HyperZero's per-layer heads", default=8, gt=0)
    hyperzero_width: int = spec("hidden width of HyperZero's per-layer heads", default=256, gt=0)
    dynamics_hidden: int = spec("hidden width of the latent dynamics model Phi", default=256, gt=0)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> "ModelConfig":
        """Build from a ``model`` section; a missing setting takes its default, anything else wrong raises one
        :class:`ConfigError` naming the key."""
        return parse(cls, dict(raw) if isinstance(raw, Mapping) else raw, what="model config",
                     hint="see the model section of config/train/default.yaml", error=ConfigError)

    def to_dict(self) -> dict[str, Any]:
        """Plain values (lists, not tuples); :meth:`from_dict` reads them back."""
        return to_plain(self)
