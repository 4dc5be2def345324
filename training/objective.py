"""The loss of each training stage as one module, so DistributedDataParallel can wrap it unchanged.

stage "pretrain": images -> encoder -> privileged regression + L_pred + L_dist (+ L_policy when the data has no
privileged state: the self-supervised path needs the action loss to keep the latents informative), plus, with
``losses.consistency_weight`` > 0, the view consistency term on a second augmented view of the first
``shaping_fraction`` of the current frames.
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
from hypergoal.training.modules.encoders import photometric_jitter, random_shift, to_float_image

STAGES = ("pretrain", "policy", "finetune")


class Objective(nn.Module):
    def __init__(self, policy: GoalPolicy, cfg: LossConfig, privileged_stats: tuple[torch.Tensor, torch.Tensor] | None,
                 pad_px: int, brightness: float = 0.0, pixel_noise_std: float = 0.0, *, contrast: float = 0.0,
                 white_balance: float = 0.0, blur_sigma_px: float = 0.0):
        """``pad_px`` and the rest: the camera augmentation of every frame the encoder sees in training, as
        ``TrainConfig``'s ``augment_*`` settings (``photometric_jitter``, ``random_shift``); 0 is off."""
        super().__init__()
        self.policy = policy
        self.cfg = cfg
        self.pad_px = pad_px
        self.brightness, self.pixel_noise_std = brightness, pixel_noise_std
        self.contrast, self.white_balance, self.blur_sigma_px = contrast, white_balance, blur_sigma_px
        mean, scale = privileged_stats if privileged_stats is not None else (torch.zeros(0), torch.ones(0))
        self.register_buffer("privileged_mean", mean, persistent=False)
        self.register_buffer("privileged_scale", scale, persistent=False)
        weights = None if cfg.privileged_weights is None else torch.tensor(cfg.privileged_weights)
        self.register_buffer("privileged_weights", weights, persistent=False)

    def _encode(self, images: torch.Tensor) -> torch.Tensor:
        x = to_float_image(images)
        if self.training:
            x = photometric_jitter(x, self.brightness, self.pixel_noise_std, contrast=self.contrast,
                                   white_balance=self.white_balance, blur_sigma_px=self.blur_sigma_px)
            x = random_shift(x, self.pad_px)
        return self.policy.encoder(x)

    def _consistency_views(self, stage: str, batch_size: int) -> int:
        """Frames given a second augmented view for the consistency term: the shaping share of the batch (at
        least 2) in pretraining while training with ``consistency_weight`` > 0, else 0 (without augmentation the
        two views would be identical)."""
        if stage != "pretrain" or not self.training or self.cfg.consistency_weight <= 0 or batch_size < 2:
            return 0
        return min(batch_size, max(2, int(round(self.cfg.shaping_fraction * batch_size))))

    def forward(self, batch: dict[str, torch.Tensor], stage: str) -> dict[str, torch.Tensor]:
        """Loss terms and ``total`` (the one to minimise) for ``stage``; batch tensors as built by the trainer."""
        return self.evaluate(batch, stage)[0]

    def evaluate(self, batch: dict[str, torch.Tensor], stage: str
                 ) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor], torch.Tensor | None]:
        """(loss terms, latents by frame name, predicted normalised action chunk or None) for ``stage``."""
        p = self.policy
        n_shape = len(batch["actions"])
        if stage == "policy":
            z = {k: batch[f"z_{k}"] for k in ("prev", "cur", "next", "goal")}
        elif stage == "pretrain" and "privileged" in batch:
            # Every sample's current frame feeds the privileged regression; the shaping losses use the next and
            # goal frames of the first ``shaping_fraction`` of the batch only, which keeps encoder steps cheap.
            n_shape = max(1, int(round(self.cfg.shaping_fraction * n_shape)))
            images = [batch["image_cur"], batch["image_next"][:n_shape], batch["image_goal"][:n_shape]]
            names = ["cur", "next", "goal"]
        else:
            names = ["prev", "cur", "next", "goal"]
            images = [batch[f"image_{k}"] for k in names]
        if stage != "policy":
            views = self._consistency_views(stage, len(batch["image_cur"]))
            if views:  # a second, independently augmented view of the first frames (augmentation draws per image)
                images.append(batch["image_cur"][:views])
                names.append("twin")
            z = dict(zip(names, self._encode(torch.cat(images)).split([len(i) for i in images])))
        out: dict[str, torch.Tensor] = {}
        twin = z.pop("twin", None)
        z_cur = z["cur"][:n_shape]
        out["pred"] = losses.prediction_loss(p.predict_next(z_cur, batch["actions"][:n_shape, 0]), z["next"])
        out["dist"] = losses.distance_hinge_loss(z_cur, z["next"], z["goal"], self.cfg.dist_margin)
        total = self.cfg.lambda_pred * out["pred"]
        if stage != "policy":
            total = total + self.cfg.lambda_dist * out["dist"]
        if twin is not None:
            out["consistency"] = losses.consistency_loss(z["cur"][:len(twin)], twin)
            total = total + self.cfg.consistency_weight * out["consistency"]
        if stage == "pretrain" and "privileged" in batch and p.privileged_head is not None:
            out["privileged"] = losses.privileged_loss(p.privileged_head(z["cur"]), batch["privileged"],
                                                       self.privileged_mean, self.privileged_scale,
                                                       self.privileged_weights)
            total = total + self.cfg.lambda_privileged * out["privileged"]
        actions = None
        if "prev" in z:
            actions = p.act(z["prev"], z["cur"], z["goal"], batch["proprio_prev"], batch["proprio_cur"])
            out["policy"] = losses.policy_loss(actions, batch["actions"])
            total = total + out["policy"]
        out["total"] = total
        return out, z, actions
