"""The loss of each training stage as one module, so DistributedDataParallel can wrap it unchanged.

stage "pretrain": images -> encoder -> privileged regression + L_pred + L_dist (+ L_policy when the data has no
privileged state: the self-supervised path needs the action loss to keep the latents informative).
stage "policy":   cached latents -> L_policy + L_pred (Phi only; with the encoder frozen L_dist has no trainable
parameters and is reported, not optimised).
stage "finetune": images -> everything, end to end.
"""

from __future__ import annotations

import torch
from torch import nn

from hypergoal.training import losses
from hypergoal.training.config import LossConfig
from hypergoal.training.models.policy import GoalPolicy
from hypergoal.training.modules.encoders import random_shift, to_float_image

STAGES = ("pretrain", "policy", "finetune")


class Objective(nn.Module):
    def __init__(self, policy: GoalPolicy, cfg: LossConfig, privileged_scale: torch.Tensor | None, pad_px: int):
        super().__init__()
        self.policy = policy
        self.cfg = cfg
        self.pad_px = pad_px
        self.register_buffer("privileged_scale", privileged_scale if privileged_scale is not None
                             else torch.ones(0), persistent=False)

    def _encode(self, images: torch.Tensor) -> torch.Tensor:
        x = to_float_image(images)
        if self.training:
            x = random_shift(x, self.pad_px)
        return self.policy.encoder(x)

    def forward(self, batch: dict[str, torch.Tensor], stage: str) -> dict[str, torch.Tensor]:
        """Loss terms and ``total`` (the one to minimise) for ``stage``; batch tensors as built by the trainer."""
        p = self.policy
        if stage == "policy":
            z = {k: batch[f"z_{k}"] for k in ("prev", "cur", "next", "goal")}
        else:
            names = ("cur", "next", "goal") if stage == "pretrain" and "privileged" in batch else \
                ("prev", "cur", "next", "goal")
            stacked = self._encode(torch.cat([batch[f"image_{k}"] for k in names]))
            z = dict(zip(names, stacked.chunk(len(names))))
        out: dict[str, torch.Tensor] = {}
        first_action = batch["actions"][:, 0]
        out["pred"] = losses.prediction_loss(p.predict_next(z["cur"], first_action), z["next"])
        out["dist"] = losses.distance_hinge_loss(z["cur"], z["next"], z["goal"], self.cfg.dist_margin)
        total = self.cfg.lambda_pred * out["pred"]
        if stage != "policy":
            total = total + self.cfg.lambda_dist * out["dist"]
        if stage == "pretrain" and "privileged" in batch and p.privileged_head is not None:
            out["privileged"] = losses.privileged_loss(p.privileged_head(z["cur"]), batch["privileged"],
                                                       self.privileged_scale)
            total = total + self.cfg.lambda_privileged * out["privileged"]
        if "prev" in z:
            actions = p.act(z["prev"], z["cur"], z["goal"], batch["proprio_prev"], batch["proprio_cur"])
            out["policy"] = losses.policy_loss(actions, batch["actions"])
            total = total + out["policy"]
        out["total"] = total
        return out
