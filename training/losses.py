"""The training objective (DESIGN §2): L = L_policy + lambda_pred * L_pred + lambda_dist * L_dist, and in encoder
pretraining the privileged regression and, with ``losses.consistency_weight`` > 0, the view consistency term."""

from __future__ import annotations

import torch
from torch.nn import functional as F


def policy_loss(predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """MSE between normalised action chunks (B, chunk, A)."""
    return F.mse_loss(predicted, target)


def prediction_loss(predicted_next: torch.Tensor, z_next: torch.Tensor) -> torch.Tensor:
    """||Phi(z_t, a_t) - z_(t+1)||^2, averaged over the batch; the target latent carries no gradient."""
    return (predicted_next - z_next.detach()).pow(2).sum(-1).mean()


def distance_hinge_loss(z_t: torch.Tensor, z_next: torch.Tensor, z_goal: torch.Tensor, margin: float = 0.0
                        ) -> torch.Tensor:
    """mean max(0, margin + d(z_(t+1), z_g) - d(z_t, z_g)), d Euclidean: later frames must be closer to the goal."""
    return F.relu(margin + (z_next - z_goal).norm(dim=-1) - (z_t - z_goal).norm(dim=-1)).mean()


def privileged_loss(predicted: torch.Tensor, target: torch.Tensor, mean: torch.Tensor, scale: torch.Tensor,
                    weights: torch.Tensor | None = None) -> torch.Tensor:
    """MSE of the privileged-state regression in standardised units: the head predicts (target - mean) / scale;
    ``weights`` (P,) scale each dimension's squared error (None: all 1).

    Standardising matters: raw targets far from zero (a plate at x = 0.46 m with a 1 cm scale) make the first
    steps fit constants with huge gradients, and the encoder then stalls at predicting the mean.
    """
    squared = (predicted - (target - mean) / scale).pow(2)
    return (squared if weights is None else squared * weights).mean()


def consistency_loss(z_view_a: torch.Tensor, z_view_b: torch.Tensor) -> torch.Tensor:
    """Normalised squared distance between two augmented views of the same frames, latents (B, Z) each, B >= 2:
    mean_i ||a_i - b_i||^2 / mean_(i != j) ||a_i - b_j||^2, the distance between the views of one frame in units of
    the distance between views of different frames in the batch.

    0 for identical views, positive otherwise. A ratio rather than the plain squared distance, so shrinking every
    latent (which would also shrink the gap between the goal and the other frames) does not lower it: what goal
    detection needs is the same frame under two exposures closer than two different frames, and that is what it
    measures. Both terms carry gradient, so the frames of the batch are also pushed apart.
    """
    squared = torch.cdist(z_view_a, z_view_b).pow(2)  # (B, B): [i, j] = ||a_i - b_j||^2
    b = squared.shape[0]
    same = squared.diagonal().mean()
    other = (squared.sum() - squared.diagonal().sum()) / (b * (b - 1))
    return same / other.clamp_min(1e-8)
