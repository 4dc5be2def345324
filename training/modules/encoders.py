"""Image encoder (trained from scratch; swappable) and proprioception encoder."""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F


class SpatialSoftmax(nn.Module):
    """Expected (x, y) image coordinates in [-1, 1] of each feature map: (B, C, H, W) -> (B, 2C)."""

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        b, c, h, w = features.shape
        weights = F.softmax(features.flatten(2), dim=-1).view(b, c, h, w)
        ys = torch.linspace(-1.0, 1.0, h, device=features.device)
        xs = torch.linspace(-1.0, 1.0, w, device=features.device)
        x = (weights.sum(2) * xs).sum(-1)
        y = (weights.sum(3) * ys).sum(-1)
        return torch.cat([x, y], dim=-1)


class ConvEncoder(nn.Module):
    """RGB image (B, 3, S, S) float in [0, 1] -> latent (B, latent_dim).

    A small conv stack at half resolution, spatial-softmax keypoints (positions are what manipulation needs)
    plus pooled features, then a linear map and LayerNorm. Sized to train on 2 CPU cores; any module with the
    same signature (e.g. a ResNet-18) can replace it. ``keypoint_temperature``: None for a plain softmax over the
    feature maps, or the initial value of a learned gain on them (a sharper softmax puts each keypoint on one
    object instead of averaging over the whole image).
    """

    def __init__(self, latent_dim: int = 64, channels: int = 32, keypoints: int = 32,
                 keypoint_temperature: float | None = None):
        super().__init__()
        if keypoint_temperature is not None:
            self.log_keypoint_temperature = nn.Parameter(torch.tensor(math.log(keypoint_temperature)))
        self.net = nn.Sequential(
            nn.Conv2d(3, channels, 5, stride=2, padding=2), nn.SiLU(),
            nn.Conv2d(channels, channels, 3, padding=1), nn.SiLU(),
            nn.Conv2d(channels, keypoints, 3, padding=1),
        )
        self.keypoints = SpatialSoftmax()
        self.head = nn.Linear(3 * keypoints, latent_dim)
        self.norm = nn.LayerNorm(latent_dim)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        features = self.net(image)
        pooled = features.mean(dim=(2, 3))
        return self.norm(self.head(torch.cat([self.keypoints(self.keypoint_logits(features)), pooled], dim=-1)))

    def keypoint_logits(self, features: torch.Tensor) -> torch.Tensor:
        """(B, K, H, W) feature maps -> the logits of their spatial softmax (scaled by the learned gain, if any)."""
        gain = getattr(self, "log_keypoint_temperature", None)
        return features if gain is None else features * gain.exp()


def to_float_image(image_uint8: torch.Tensor) -> torch.Tensor:
    """(B, S, S, 3) uint8 -> (B, 3, S, S) float in [0, 1]."""
    return image_uint8.permute(0, 3, 1, 2).float().div_(255.0)


def photometric_jitter(image: torch.Tensor, brightness: float, pixel_noise_std: float,
                       generator: torch.Generator | None = None) -> torch.Tensor:
    """What a real camera does to a frame, for augmentation: (B, 3, S, S) in [0, 1] times a gain drawn per image
    from [1 - brightness, 1 + brightness], plus Gaussian noise of ``pixel_noise_std`` [0-255 units] per pixel,
    clipped to [0, 1] (the degradations of ``SimArm``'s camera perturbation)."""
    if brightness <= 0 and pixel_noise_std <= 0:
        return image
    b = image.shape[0]
    gain = 1.0 + brightness * (2.0 * torch.rand(b, 1, 1, 1, generator=generator) - 1.0)
    out = image * gain
    if pixel_noise_std > 0:
        out = out + torch.randn(image.shape, generator=generator) * (pixel_noise_std / 255.0)
    return out.clamp(0.0, 1.0)


def random_shift(image: torch.Tensor, pad_px: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Random-shift augmentation: pad by replicating edges, crop back at a random offset per sample."""
    if pad_px <= 0:
        return image
    b, _, h, w = image.shape
    padded = F.pad(image, (pad_px,) * 4, mode="replicate")
    dx = torch.randint(0, 2 * pad_px + 1, (b,), generator=generator)
    dy = torch.randint(0, 2 * pad_px + 1, (b,), generator=generator)
    rows = (dy.view(b, 1) + torch.arange(h).view(1, h))  # (B, H)
    cols = (dx.view(b, 1) + torch.arange(w).view(1, w))  # (B, W)
    idx_b = torch.arange(b).view(b, 1, 1)
    out = padded.permute(0, 2, 3, 1)[idx_b, rows.view(b, h, 1), cols.view(b, 1, w)]
    return out.permute(0, 3, 1, 2)


class ProprioEncoder(nn.Module):
    """Normalised proprioception (B, 8) -> (B, out_dim): one linear layer with SiLU."""

    def __init__(self, in_dim: int, out_dim: int = 16):
        super().__init__()
        self.linear = nn.Linear(in_dim, out_dim)

    def forward(self, proprio: torch.Tensor) -> torch.Tensor:
        return F.silu(self.linear(proprio))
